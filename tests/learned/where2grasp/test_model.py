import numpy as np
import pytest
import torch

from learned.points.point_mae import MAEHeadConfig, PointMAEConfig, PointMAEEncoder, PointMAEPretrainer
from learned.where2grasp.model import (
    Where2Grasp,
    Where2GraspConfig,
    anchor_probabilities,
    load_point_mae_checkpoint,
    sample_anchors,
)

TINY = Where2GraspConfig(encoder=PointMAEConfig(num_groups=16, group_size=8, width=32, depth=1, heads=2,
                                                token_hidden=(16, 32, 64)), point_width=16, head_hidden=(32,))


def tiny(seed=0):
    torch.manual_seed(seed)
    return Where2Grasp(TINY).eval()


def cloud(n=256, seed=0):
    return torch.rand(n, 3, generator=torch.Generator().manual_seed(seed)) * 0.1


def test_scores_shape_and_range():
    model = tiny()
    s = model.predict(cloud())
    assert s.shape == (256,) and (s >= 0).all() and (s <= 1).all()
    assert model(torch.stack([cloud(), cloud(seed=1)])).shape == (2, 256)


@pytest.mark.parametrize("points, problem", [
    (np.zeros((0, 3)), "empty"),
    (np.full((64, 3), np.nan), "non-finite"),
    (np.zeros((64, 2)), "expected shape"),
    (np.zeros(10), "expected shape"),
])
def test_bad_point_clouds(points, problem):
    with pytest.raises(ValueError, match=problem):
        tiny().predict(points)


def test_a_cloud_smaller_than_the_encoder_groups_is_scored_with_its_points_repeated():
    """10 points, 16 groups of 8: the model alone refuses them; ``predict`` scores them as the
    cloud repeated to 16 points, where each copy scores alike."""
    model, points = tiny(), cloud(10)
    with pytest.raises(ValueError, match="points: 10 points, fewer than the 16 the encoder groups"):
        model(points)
    repeated = model(points[torch.arange(16) % 10][None])[0].detach().numpy()
    assert np.allclose(repeated[:6], repeated[10:], atol=1e-6)
    assert np.allclose(model.predict(points), repeated[:10], atol=1e-6)


def test_save_and_from_pretrained_round_trip(tmp_path):
    model = tiny()
    model.save_pretrained(tmp_path / "w")
    assert sorted(p.name for p in (tmp_path / "w").iterdir()) == ["config.json", "model.safetensors"]
    again = Where2Grasp.from_pretrained(tmp_path / "w")
    assert np.allclose(again.predict(cloud()), model.predict(cloud()))
    with pytest.raises(FileNotFoundError, match="missing model.safetensors"):
        Where2Grasp.from_pretrained(tmp_path)


def point_mae_layout(encoder: PointMAEEncoder, prefix="module.MAE_encoder.") -> dict:
    """A checkpoint as the public Point-MAE pretraining writes it (encoder, decoder, mask token, epoch)."""
    mae = PointMAEPretrainer(encoder, MAEHeadConfig(decoder_depth=1, decoder_heads=2))
    base = {prefix + k: v.clone() for k, v in encoder.state_dict().items()}
    base.update({"module.MAE_decoder." + k: v.clone() for k, v in mae.decoder.state_dict().items()})
    base["module.mask_token"] = mae.mask_token.detach().clone()
    return {"base_model": base, "epoch": 300, "metrics": {"acc": 0.0}}


@pytest.mark.parametrize("prefix", ["module.MAE_encoder.", "MAE_encoder.", "module.base_model."])
def test_point_mae_checkpoint_layout_loads(tmp_path, prefix):
    source = tiny(seed=1)
    path = tmp_path / "pretrain.pth"
    torch.save(point_mae_layout(source.encoder, prefix), path)
    model = tiny(seed=2)
    load_point_mae_checkpoint(model, path)
    for k, v in source.encoder.state_dict().items():
        assert torch.equal(model.encoder.state_dict()[k], v), k


def test_point_mae_checkpoint_missing_and_misshaped_keys(tmp_path):
    ckpt = point_mae_layout(tiny(seed=1).encoder)
    del ckpt["base_model"]["module.MAE_encoder.blocks.blocks.0.attn.qkv.weight"]
    torch.save(ckpt, tmp_path / "missing.pth")
    with pytest.raises(ValueError, match=r"missing keys: blocks\.blocks\.0\.attn\.qkv\.weight"):
        load_point_mae_checkpoint(tiny(), tmp_path / "missing.pth")
    ckpt = point_mae_layout(tiny(seed=1).encoder)
    ckpt["base_model"]["module.MAE_encoder.norm.weight"] = torch.ones(7)
    torch.save(ckpt, tmp_path / "misshaped.pth")
    with pytest.raises(ValueError, match=r"misshaped keys: norm\.weight: checkpoint \(7,\), model \(32,\)"):
        load_point_mae_checkpoint(tiny(), tmp_path / "misshaped.pth")
    torch.save({"state_dict": {}}, tmp_path / "foreign.pth")
    with pytest.raises(ValueError, match="no keys under"):
        load_point_mae_checkpoint(tiny(), tmp_path / "foreign.pth")


def test_shapenet_layout_names_match_the_public_code():
    state = PointMAEEncoder(PointMAEConfig.shapenet()).state_dict()
    assert state["blocks.blocks.11.attn.qkv.weight"].shape == (1152, 384)
    for key in ("encoder.first_conv.0.weight", "encoder.first_conv.1.running_mean", "encoder.second_conv.3.weight",
                "pos_embed.2.weight", "blocks.blocks.0.mlp.fc2.bias", "blocks.blocks.0.norm1.weight", "norm.bias"):
        assert key in state


def test_mae_pretraining_loss_is_differentiable():
    model = tiny()
    mae = PointMAEPretrainer(model.encoder, MAEHeadConfig(decoder_depth=1, decoder_heads=2))
    loss = mae(torch.stack([cloud(), cloud(seed=3)]), torch.Generator().manual_seed(0))
    loss.backward()
    assert loss.item() > 0 and model.encoder.encoder.first_conv[0].weight.grad is not None


def test_anchor_sampling():
    s = torch.tensor([0.0, 0.5, 1.0, 0.2])
    p = anchor_probabilities(s, beta=2.0)
    assert torch.allclose(p.sum(), torch.tensor(1.0, dtype=p.dtype)) and int(p.argmax()) == 2
    assert torch.allclose(p[2] / p[1], torch.tensor(np.exp(1.0), dtype=p.dtype))
    a = sample_anchors(s, 2.0, 3, torch.Generator().manual_seed(0))
    assert torch.equal(a, sample_anchors(s, 2.0, 3, torch.Generator().manual_seed(0))) and len(set(a.tolist())) == 3
    assert sample_anchors(s, 1000.0, 1, torch.Generator().manual_seed(0)).tolist() == [2]
    with pytest.raises(ValueError, match="exceeds"):
        sample_anchors(s, 1.0, 5)
    with pytest.raises(ValueError, match="non-finite"):
        anchor_probabilities(torch.tensor([0.1, float("nan")]))


class _BoxLibrary:
    """A stand-in ObjectLibrary of a few analytic boxes (no mesh processing)."""

    def __init__(self):
        from types import SimpleNamespace
        rng = np.random.default_rng(0)
        self.assets = {}
        for i, half in enumerate([(0.03, 0.03, 0.08), (0.02, 0.05, 0.05), (0.04, 0.04, 0.04)]):
            half = np.array(half)
            p = rng.uniform(-1, 1, size=(128, 3)) * half
            axis = rng.integers(0, 3, size=128)
            sign = rng.choice([-1.0, 1.0], size=128)
            p[np.arange(128), axis] = sign * half[axis]
            n = np.zeros((128, 3))
            n[np.arange(128), axis] = sign

            class Sdf:
                def query(self, q, half=half):
                    d = np.abs(q) - half
                    return np.linalg.norm(np.maximum(d, 0), axis=1) + np.minimum(d.max(1), 0)
            self.assets[f"box/{i}"] = SimpleNamespace(points_O=p, normals_O=n, sdf=Sdf())

    def training_ids(self):
        return sorted(self.assets)

    def info(self, i):
        from types import SimpleNamespace
        return SimpleNamespace(category="box")

    def load(self, i):
        return self.assets[i]


def test_training_writes_checkpoints_and_resumes_exactly(tmp_path):
    import shutil

    from learned.training.optim import OptimConfig
    from learned.training.where2grasp import TrainConfig, train
    config = TrainConfig(model=TINY, mae=MAEHeadConfig(decoder_depth=1, decoder_heads=2), pretrain_epochs=1, epochs=2,
                         steps_per_epoch=2, batch_size=2, optim=OptimConfig(weight_decay=0.05, warmup_steps=1),
                         val_fraction=0.34, scales=[1.0, 1.2])
    library = _BoxLibrary()
    first = train(config, tmp_path / "run", library)
    assert (tmp_path / "run" / "checkpoint_0002" / "model.safetensors").is_file()
    reference = Where2Grasp.from_pretrained(first).predict(cloud())
    shutil.rmtree(tmp_path / "run" / "checkpoint_0002")
    shutil.rmtree(first)
    again = train(config, tmp_path / "run", library)
    assert np.allclose(Where2Grasp.from_pretrained(again).predict(cloud()), reference, atol=1e-6)
    with pytest.raises(ValueError, match="not training ids"):
        train(TrainConfig(object_ids=["unseen/x"]), tmp_path / "other", library)
