"""The training run directory: claimed for one config, resumed from its latest checkpoint."""

import json
from dataclasses import dataclass, field, replace

import numpy as np
import pytest
import torch

from hand_models import HandSpec
from learned.provenance import Provenance
from learned.tactile.encoder import MlpTactileEncoder, TactileEncoderConfig
from learned.training.checkpoints import load_optimizer
from learned.training.run_directory import CONFIG_FILE, RunDirectory


@dataclass
class Inner:
    width: int = 4


@dataclass
class Config:
    lr: float = 1e-3
    inner: Inner = field(default_factory=Inner)
    ids: list[str] = field(default_factory=list)


def step(module, opt):
    loss = module(torch.ones(1, 2)).square().sum()
    opt.zero_grad()
    loss.backward()
    opt.step()
    return loss.item()


def test_claim_refuses_another_config_naming_the_keys(tmp_path):
    RunDirectory(tmp_path / "run", Config())
    assert "lr: 0.001" in (tmp_path / "run" / CONFIG_FILE).read_text()
    RunDirectory(tmp_path / "run", Config())  # the same config: claimed again
    changed = Config(lr=5e-4, inner=Inner(width=8))
    with pytest.raises(ValueError, match=r"different config .*: inner\.width, lr differ"):
        RunDirectory(tmp_path / "run", changed)
    (tmp_path / "run" / CONFIG_FILE).write_text("lr: 0.001\nwidth: 4\n")  # a file this config cannot read
    with pytest.raises(ValueError, match="key 'width' is not a field of Config"):
        RunDirectory(tmp_path / "run", Config())


def test_resume_restores_the_latest_checkpoint_history_and_generators(tmp_path):
    torch.manual_seed(0)
    module = torch.nn.Linear(2, 1)
    opt = torch.optim.AdamW(module.parameters(), lr=0.1)
    rng, gen = np.random.default_rng(0), torch.Generator().manual_seed(0)
    run = RunDirectory(tmp_path, Config())
    assert run.resume(rng, gen) is None
    for epoch in range(3):
        run.log({"epoch": epoch, "loss": step(module, opt)})
        rng.random(), torch.rand(1, generator=gen)
        run.save_checkpoint(epoch, module.state_dict(), opt, rng, gen, epoch=epoch)
    expected = (rng.random(), torch.rand(1, generator=gen).item(), step(module, opt))

    again = RunDirectory(tmp_path, Config())
    module2 = torch.nn.Linear(2, 1)
    opt2 = torch.optim.AdamW(module2.parameters(), lr=0.1)
    rng2, gen2 = np.random.default_rng(99), torch.Generator().manual_seed(99)
    resumed = again.resume(rng2, gen2)
    assert resumed.checkpoint.name == "checkpoint_0002" and resumed.state == {"epoch": 2}
    assert [r["epoch"] for r in again.history] == [0, 1, 2]
    module2.load_state_dict(resumed.tensors)
    load_optimizer(opt2, resumed.optimizer)
    assert (rng2.random(), torch.rand(1, generator=gen2).item(), step(module2, opt2)) == expected
    lines = (tmp_path / "history.jsonl").read_text().splitlines()
    assert [json.loads(line)["epoch"] for line in lines] == [0, 1, 2]


def test_an_incomplete_checkpoint_is_not_resumed(tmp_path):
    module = torch.nn.Linear(2, 1)
    opt = torch.optim.AdamW(module.parameters())
    rng, gen = np.random.default_rng(0), torch.Generator().manual_seed(0)
    run = RunDirectory(tmp_path, replace(Config(), ids=["a"]))
    run.save_checkpoint(1, module.state_dict(), opt, rng, gen, epoch=1)
    (tmp_path / "checkpoint_0002").mkdir()  # a crash before state.json
    assert run.resume(rng, gen).checkpoint.name == "checkpoint_0001"


def test_history_is_strict_json_with_non_finite_values_named(tmp_path):
    run = RunDirectory(tmp_path / "run", Config())
    run.log({"step": 1, "loss": 0.5, "val_loss": float("nan")})
    run.log({"step": 2, "loss": float("inf"), "val_loss": 0.25})

    def refuse(constant):
        raise ValueError(constant)
    history = (tmp_path / "run" / "history.jsonl").read_text().splitlines()
    lines = [json.loads(line, parse_constant=refuse) for line in history]
    assert lines == [{"step": 1, "loss": 0.5, "val_loss": None, "non_finite": ["val_loss"]},
                     {"step": 2, "loss": None, "val_loss": 0.25, "non_finite": ["loss"]}]


def test_a_diverged_model_is_refused_and_not_written(tmp_path):
    config = TactileEncoderConfig.for_hand(HandSpec.load(), token_dim=8, hidden=16, rounds=1, z_dim=4,
                                           projector_dim=4)
    encoder = MlpTactileEncoder(config)
    with torch.no_grad():
        next(encoder.parameters()).fill_(float("nan"))  # what NaN losses leave behind
    run = RunDirectory(tmp_path / "run", Config())
    with pytest.raises(ValueError, match=r"training diverged: non-finite weights in 1 tensor\(s\) .*no model written"):
        run.save_model(encoder, Provenance(trained_on=("a",), selected_on=("b",)))
    assert not (tmp_path / "run" / "model").exists()
    with torch.no_grad():
        next(encoder.parameters()).fill_(0.5)
    assert (run.save_model(encoder, Provenance(trained_on=("a",), selected_on=("b",))) / "model.safetensors").is_file()
