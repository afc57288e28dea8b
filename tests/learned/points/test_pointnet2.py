import json

import pytest
import torch

from learned.config_io import config_from_dict, config_to_dict
from learned.points.ops import ball_query
from learned.points.pointnet2 import PointNet2Config, PointNet2Encoder


def object_cloud(batch: int, n: int, seed: int, dtype=torch.float32) -> torch.Tensor:
    """Points on ellipsoids 6-14 cm across, centred at the origin, in metres."""
    g = torch.Generator().manual_seed(seed)
    d = torch.randn(batch, n, 3, generator=g, dtype=torch.float64)
    axes = 0.03 + 0.04 * torch.rand(batch, 1, 3, generator=g, dtype=torch.float64)
    return (d / d.norm(dim=-1, keepdim=True) * axes).to(dtype)


def test_ball_query_keeps_the_nearest_within_the_radius_and_pads_with_the_first():
    g = torch.Generator().manual_seed(0)
    p, q = torch.rand(2, 300, 3, generator=g), torch.rand(2, 20, 3, generator=g)
    radius, k = 0.15, 8
    index = ball_query(q, p, radius, k)
    d2 = ((q[:, :, None] - p[:, None]) ** 2).sum(-1)
    for b in range(2):
        for m in range(20):
            order = d2[b, m].argsort()
            inside = [int(i) for i in order[:k] if d2[b, m, i] <= radius ** 2]
            expected = inside + [int(order[0])] * (k - len(inside))
            assert index[b, m].tolist() == expected
    far = torch.full((1, 1, 3), 10.0)
    nearest = ((p[0] - far[0, 0]) ** 2).sum(-1).argmin()
    assert ball_query(far, p[:1], radius, k)[0, 0].tolist() == [int(nearest)] * k  # empty ball: the nearest point


def test_encoder_shape_determinism_and_generator():
    torch.manual_seed(0)
    encoder = PointNet2Encoder(PointNet2Config(extra_channels=1)).eval()
    p = object_cloud(2, 1024, seed=1)
    s = torch.rand(2, 1024, 1, generator=torch.Generator().manual_seed(2))
    with torch.no_grad():
        c = encoder(p, s)
        assert c.shape == (2, 256) and torch.isfinite(c).all()
        assert torch.equal(c, encoder(p, s))
        random_start = encoder(p, s, generator=torch.Generator().manual_seed(3))
    assert not torch.allclose(c, random_start)  # a random FPS start picks other centroids


def test_global_feature_is_invariant_to_the_point_order():
    torch.manual_seed(0)
    encoder = PointNet2Encoder(PointNet2Config(extra_channels=1)).double().eval()
    p = object_cloud(2, 1024, seed=4, dtype=torch.float64)
    s = torch.rand(2, 1024, 1, generator=torch.Generator().manual_seed(5), dtype=torch.float64)
    perm = torch.randperm(1024, generator=torch.Generator().manual_seed(6))
    with torch.no_grad():
        c, c_perm = encoder(p, s), encoder(p[:, perm], s[:, perm])
    assert (c - c_perm).abs().max() < 1e-9


def test_extra_channel_changes_the_feature_and_batching_does_not():
    torch.manual_seed(0)
    encoder = PointNet2Encoder(PointNet2Config(extra_channels=1)).eval()
    p = object_cloud(2, 1024, seed=7)
    s = torch.rand(2, 1024, 1, generator=torch.Generator().manual_seed(8))
    with torch.no_grad():
        c = encoder(p, s)
        assert (c - encoder(p, 1 - s)).abs().max() > 1e-3  # the score channel reaches c_P
        assert torch.allclose(encoder(p[1:], s[1:]), c[1:], atol=1e-5)  # one cloud ignores the rest of the batch


def test_wrong_inputs_raise_naming_the_shapes():
    encoder = PointNet2Encoder(PointNet2Config(extra_channels=1))
    p = object_cloud(2, 1024, seed=9)
    with pytest.raises(ValueError, match=r"extra must be .*\(2, 1024, 1\).*got \(2, 1024, 2\)"):
        encoder(p, torch.zeros(2, 1024, 2))
    with pytest.raises(ValueError, match="got None"):
        encoder(p)
    with pytest.raises(ValueError, match=r"\(B, N, 3\), got \(2, 1024, 4\)"):
        encoder(torch.zeros(2, 1024, 4), torch.zeros(2, 1024, 1))
    with pytest.raises(ValueError, match="100 points, fewer than"):
        encoder(p[:, :100], torch.zeros(2, 100, 1))
    with pytest.raises(ValueError, match="one entry per SA level"):
        PointNet2Config(radii=(0.02,))


def test_config_round_trips_through_json():
    config = PointNet2Config(extra_channels=1, sa_mlps=((16, 32), (32, 64)), global_mlp=(64, 128))
    round_trip = json.loads(json.dumps(config_to_dict(config)))
    assert config_from_dict(PointNet2Config, round_trip, "c", complete=True) == config
    with pytest.raises(ValueError, match=r"c: key 'radii\[1\]' expected float, got str"):
        config_from_dict(PointNet2Config, {"radii": [0.02, "x"]}, "c")
