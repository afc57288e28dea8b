import numpy as np
import pytest
import torch

from hand_models import HandSpec, rotation_6d_to_matrix
from learned.diffusion.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig
from learned.where2grasp.model import Where2Grasp
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary


@pytest.fixture(scope="module")
def hand():
    return HandSpec.load()


@pytest.fixture(scope="module")
def can():
    return ObjectLibrary.default().load(DEFAULT_OBJECT_ID)


def model(hand, anchored=True, seed=0):
    torch.manual_seed(seed)
    return GraspDiffusion(GraspDiffusionConfig.for_hand(hand, anchored=anchored)).double().eval()


def test_q_encoding_round_trips_and_decoding_is_valid(hand):
    m = model(hand)
    generator = torch.Generator().manual_seed(0)
    theta = torch.from_numpy(hand.lower + (hand.upper - hand.lower) * np.random.default_rng(0).random((5, 20)))
    R = torch.linalg.qr(torch.randn(5, 3, 3, generator=generator, dtype=torch.float64))[0]
    q = torch.cat([0.05 * torch.randn(5, 3, generator=generator, dtype=torch.float64), R[..., :, 0], R[..., :, 1],
                   theta], dim=-1)
    origin = q[:, :3] + 0.004
    assert torch.allclose(m.decode_q(m.encode_q(q, origin), origin), q, atol=1e-12)
    assert torch.allclose(m.decode_q(m.encode_q(q, None), None), q, atol=1e-12)
    # Any network output decodes to an orthonormal rotation and joints inside their limits.
    z = 3 * torch.randn(7, 29, generator=generator, dtype=torch.float64)
    decoded = m.decode_q(z, None)
    R_OH = rotation_6d_to_matrix(decoded[:, 3:9])
    assert torch.allclose(R_OH.transpose(1, 2) @ R_OH, torch.eye(3, dtype=torch.float64).expand(7, 3, 3), atol=1e-12)
    assert np.all(decoded[:, 9:].numpy() >= hand.lower - 1e-12) and np.all(decoded[:, 9:].numpy() <= hand.upper + 1e-12)


def test_hand_stage_recentring_is_exact(hand, can):
    """Translating the cloud and the palm position by d translates every sampled grasp by d."""
    m = model(hand)
    points = torch.from_numpy(can.points_O[:512])
    scores = torch.rand(512, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    palm = points[:6] + 0.03
    d = torch.tensor([0.2, -0.1, 0.05], dtype=torch.float64)
    here = m.sample_hand(points, scores, palm, 6, torch.Generator().manual_seed(2))
    there = m.sample_hand(points + d, scores, palm + d, 6, torch.Generator().manual_seed(2))
    assert torch.allclose(there[:, :3] - d, here[:, :3], atol=1e-9)
    assert torch.allclose(there[:, 3:], here[:, 3:], atol=1e-9)
    # and the re-centred feature is the feature of the re-centred cloud
    encoder = m.hand_stage.encoder
    extra = scores[None, :, None].expand(6, -1, -1)
    direct = encoder((points[None] - palm[:, None]), extra)
    pooled = encoder.pool(*encoder.local(points[None].expand(6, -1, -1), extra), origin=palm)
    assert torch.allclose(direct, pooled, atol=1e-10)


@pytest.mark.parametrize("anchored", [True, False])
def test_sampling_shapes_determinism_and_anchors(hand, can, anchored):
    m = model(hand, anchored)
    scores = np.zeros(len(can.points_O))
    scores[:10] = 1.0  # with beta = 10 nearly every anchor comes from these points
    a = m.sample(can.points_O, can.normals_O, scores, 4, 3, torch.Generator().manual_seed(0))
    b = m.sample(can.points_O, can.normals_O, scores, 4, 3, torch.Generator().manual_seed(0))
    assert a.q.shape == (12, 29) and torch.equal(a.q, b.q)
    if anchored:
        assert a.anchor_index.shape == (12,) and torch.equal(a.anchor_index[::3].repeat_interleave(3), a.anchor_index)
        assert (a.anchor_index < 10).float().mean() > 0.5
        assert torch.equal(a.palm_O[::3].repeat_interleave(3, dim=0), a.palm_O)
    else:
        assert torch.all(a.anchor_index == -1)


@pytest.mark.parametrize("anchored", [True, False])
def test_a_cloud_smaller_than_the_encoders_input_is_planned_from_all_its_points(hand, can, anchored):
    """A small object far from the camera: 200 points, every one seen by the encoders."""
    m = model(hand, anchored)
    few = np.random.default_rng(0).choice(len(can.points_O), 200, replace=False)
    index = m._subsample_index(torch.as_tensor(can.points_O[few]))
    assert len(index) == m.config.num_points and set(index.tolist()) == set(range(200))
    samples = m.sample(can.points_O[few], can.normals_O[few], np.zeros(200), 2, 2, torch.Generator().manual_seed(0))
    assert samples.q.shape == (4, 29) and torch.isfinite(samples.q).all()
    if anchored:
        assert samples.anchor_index.max() < 200


def test_bad_input_is_a_clear_error(hand, can, tmp_path):
    m = model(hand)
    g = torch.Generator().manual_seed(0)
    with pytest.raises(ValueError, match=r"GraspDiffusion.sample: points must have shape \(N, 3\)"):
        m.sample(can.points_O[:, :2], can.normals_O, np.zeros(1024), 2, 2, g)
    with pytest.raises(ValueError, match="1024 of 1024 normals have zero length"):
        m.sample(can.points_O, np.zeros_like(can.normals_O), np.zeros(1024), 2, 2, g)
    with pytest.raises(ValueError, match="K = 0 and grasps_per_anchor M = 2"):
        m.sample(can.points_O, can.normals_O, np.zeros(1024), 0, 2, g)
    with pytest.raises(ValueError, match="M = 0"):
        m.sample(can.points_O, can.normals_O, np.zeros(1024), 2, 0, g)
    with pytest.raises(ValueError, match="scores must be 1024 finite values"):
        m.sample(can.points_O, can.normals_O, np.zeros(10), 2, 2, g)
    Where2Grasp().save_pretrained(tmp_path / "w2g")
    with pytest.raises(ValueError, match="describes a 'where2grasp' model, not grasp_diffusion"):
        GraspDiffusion.from_pretrained(tmp_path / "w2g")
    with pytest.raises(FileNotFoundError, match="missing model.safetensors"):
        GraspDiffusion.from_pretrained(tmp_path / "nothing")


def test_save_and_from_pretrained_round_trip(hand, can, tmp_path):
    m = model(hand).float()
    m.save_pretrained(tmp_path / "m")
    loaded = GraspDiffusion.from_pretrained(tmp_path / "m")
    scores = np.linspace(0, 1, 1024)
    a = m.sample(can.points_O, can.normals_O, scores, 2, 2, torch.Generator().manual_seed(3))
    b = loaded.sample(can.points_O, can.normals_O, scores, 2, 2, torch.Generator().manual_seed(3))
    assert torch.equal(a.q, b.q)
    unanchored = model(hand, anchored=False).float()
    unanchored.save_pretrained(tmp_path / "u")
    with pytest.raises(ValueError, match="misshaped|missing"):
        from safetensors.torch import load_file

        from learned.tensor_files import load_state_checked
        load_state_checked(m, load_file(str(tmp_path / "u" / "model.safetensors")), "u", strict=True)
