"""Every check of the save/load base, for both models: each bad directory is one named error."""

import json

import pytest
import torch
from safetensors.torch import load_file, save_file

from hand_models import HandSpec
from learned.diffusion import DenoiserConfig
from learned.diffusion.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig
from learned.points.point_mae import PointMAEConfig
from learned.points.pointnet2 import PointNet2Config
from learned.pretrained import CONFIG_FILE, WEIGHTS_FILE
from learned.provenance import Provenance
from learned.tensor_files import file_sha256
from learned.where2grasp.model import Where2Grasp, Where2GraspConfig

PROVENANCE = Provenance(trained_on=("procedural/can_01", "procedural/box_02"), selected_on=("procedural/can_03",))


def tiny_where2grasp():
    return Where2Grasp(Where2GraspConfig(encoder=PointMAEConfig(num_groups=8, group_size=8, width=16, depth=1, heads=2,
                                                                token_hidden=(8, 16, 16)), point_width=8,
                                         head_hidden=(16,)))


def tiny_diffusion():
    small = DenoiserConfig(width=16, blocks=1, time_embed_dim=8)
    return GraspDiffusion(GraspDiffusionConfig.for_hand(
        HandSpec.load(), encoder=PointNet2Config(centroids=(16, 8), sa_mlps=((8,), (8,)), global_mlp=(8,),
                                                 feature_dim=16),
        hand_denoiser=small, palm_denoiser=small, embed_dim=8))


MODELS = {"where2grasp": (Where2Grasp, tiny_where2grasp), "diffusion": (GraspDiffusion, tiny_diffusion)}


@pytest.fixture(params=sorted(MODELS))
def saved(request, tmp_path):
    """(model class, the saved model, its directory)."""
    cls, make = MODELS[request.param]
    torch.manual_seed(0)
    model = make()
    return cls, model, model.save_pretrained(tmp_path / "m", PROVENANCE)


def rewrite_tensors(directory, tensors):
    """Replaces the weights and records their digest, so that only the tensor checks can object."""
    save_file(tensors, str(directory / WEIGHTS_FILE))
    edit_config(directory, lambda c: c.update(weights_sha256=file_sha256(directory / WEIGHTS_FILE)))


def edit_config(directory, change):
    config = json.loads((directory / CONFIG_FILE).read_text())
    change(config)
    (directory / CONFIG_FILE).write_text(json.dumps(config))


def test_round_trip_keeps_tensors_config_and_provenance(saved):
    cls, model, directory = saved
    loaded = cls.from_pretrained(directory)
    assert loaded.config == model.config and loaded.provenance == PROVENANCE and not loaded.training
    assert all(torch.equal(v, loaded.state_dict()[k]) for k, v in model.state_dict().items())
    stored = json.loads((directory / CONFIG_FILE).read_text())
    assert stored["weights_sha256"] == file_sha256(directory / WEIGHTS_FILE)
    assert stored["provenance"]["trained_on"] == ["procedural/box_02", "procedural/can_01"]


@pytest.mark.parametrize("name", [WEIGHTS_FILE, CONFIG_FILE])
def test_missing_file(saved, name):
    cls, _, directory = saved
    (directory / name).unlink()
    with pytest.raises(FileNotFoundError, match=f"'{directory}': missing {name}"):
        cls.from_pretrained(directory)


def test_truncated_weights(saved):
    cls, _, directory = saved
    path = directory / WEIGHTS_FILE
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ValueError, match=f"'{path}': digest mismatch .* changed or truncated"):
        cls.from_pretrained(directory)
    edit_config(directory, lambda c: c.update(weights_sha256=file_sha256(path)))  # the digest cannot help
    with pytest.raises(ValueError, match=f"'{path}': not a readable safetensors file"):
        cls.from_pretrained(directory)


def test_flipped_payload_byte(saved):
    cls, _, directory = saved
    path = directory / WEIGHTS_FILE
    data = bytearray(path.read_bytes())
    data[-10] ^= 0x01  # inside the last tensor's payload: the file still parses
    path.write_bytes(bytes(data))
    load_file(str(path))
    with pytest.raises(ValueError, match="digest mismatch"):
        cls.from_pretrained(directory)


def test_extra_missing_and_misshaped_tensors(saved):
    cls, model, directory = saved
    state = {k: v.contiguous() for k, v in model.state_dict().items()}
    rewrite_tensors(directory, {**state, "extra.weight": torch.zeros(2)})
    with pytest.raises(ValueError, match=r"1 unexpected keys: extra\.weight"):
        cls.from_pretrained(directory)
    first = min(state)
    rewrite_tensors(directory, {k: v for k, v in state.items() if k != first})
    with pytest.raises(ValueError, match=f"1 missing keys: {first}"):
        cls.from_pretrained(directory)
    rewrite_tensors(directory, {**state, first: torch.zeros(3, 1, 7)})
    with pytest.raises(ValueError, match=f"misshaped keys: {first}: checkpoint \\(3, 1, 7\\)"):
        cls.from_pretrained(directory)


def test_non_finite_tensor_is_named(saved):
    cls, model, directory = saved
    state = {k: v.contiguous() for k, v in model.state_dict().items()}
    name = next(k for k, v in state.items() if v.is_floating_point() and v.numel() > 1)
    rewrite_tensors(directory, {**state, name: torch.full_like(state[name], float("nan"))})
    with pytest.raises(ValueError, match=f"non-finite values in {name} "):
        cls.from_pretrained(directory)


def test_foreign_and_broken_config(saved):
    cls, _, directory = saved
    other = "grasp_diffusion" if cls is Where2Grasp else "where2grasp"
    path = directory / CONFIG_FILE
    good = path.read_text()
    edit_config(directory, lambda c: c.update(model=other))
    with pytest.raises(ValueError, match=f"'{path}': describes a '{other}' model, not {cls.model_name}"):
        cls.from_pretrained(directory)
    path.write_text(good[:-20])
    with pytest.raises(ValueError, match=f"'{path}': not JSON"):
        cls.from_pretrained(directory)
    path.write_text("[1, 2]")
    with pytest.raises(ValueError, match="expected a JSON object, got list"):
        cls.from_pretrained(directory)
    path.write_text(good)
    edit_config(directory, lambda c: c.pop("weights_sha256"))
    with pytest.raises(ValueError, match="key 'weights_sha256' is missing"):
        cls.from_pretrained(directory)


def test_unknown_and_missing_config_keys_are_named(saved):
    cls, _, directory = saved
    path = directory / CONFIG_FILE
    good = path.read_text()
    edit_config(directory, lambda c: c["config"]["encoder"].update(widht=3))
    with pytest.raises(ValueError, match=f"'{path}': config: key 'encoder.widht' is not a field of "):
        cls.from_pretrained(directory)
    path.write_text(good)
    edit_config(directory, lambda c: c["config"].pop("encoder"))
    with pytest.raises(ValueError, match="config: key 'encoder' is missing"):
        cls.from_pretrained(directory)
    path.write_text(good)
    edit_config(directory, lambda c: c["provenance"].update(trained_onn=[]))
    with pytest.raises(ValueError, match="provenance: key 'trained_onn' is not a field of Provenance"):
        cls.from_pretrained(directory)
