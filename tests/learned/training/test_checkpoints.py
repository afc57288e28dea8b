"""Checkpoints carry their files' digests: a damaged one is refused, naming the file, and a resume
falls back to the previous good one (saying so), ending where the undamaged run ended."""

import hashlib
import json
import re
import shutil
from dataclasses import dataclass, field

import numpy as np
import pytest
import torch

from learned.training.checkpoints import DIGESTS, MODEL, OPTIMIZER, STATE, load_checkpoint
from learned.training.optim import OptimConfig, make_optimizer
from learned.training.run_directory import RunDirectory


@dataclass
class Steps:
    steps: int = 8
    steps_per_epoch: int = 2
    optim: OptimConfig = field(default_factory=lambda: OptimConfig(lr=0.05, warmup_steps=1))


def run(out_dir) -> dict[str, torch.Tensor]:
    """An 8-step run (a checkpoint every 2) of a small module on seeded noise, resumed when
    ``out_dir`` holds one; its final weights."""
    torch.manual_seed(0)
    module = torch.nn.Linear(4, 3)
    config = Steps()
    opt = make_optimizer(module.parameters(), config.optim)
    rng, gen = np.random.default_rng(0), torch.Generator().manual_seed(0)

    def step():
        x = torch.from_numpy(rng.normal(size=(8, 4))).float() + torch.randn(8, 4, generator=gen)
        loss = (module(x) - 1.0).square().mean()
        loss.backward()
        return {"loss": loss.item()}

    RunDirectory(out_dir, config).train_steps(module, opt, rng, gen, config, step, lambda: {}, "test")
    return {k: v.clone() for k, v in module.state_dict().items()}


def flip_byte(path, offset: int = -1) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x01
    path.write_bytes(bytes(data))


def damage(path) -> None:
    """One byte changed such that the file still parses: the last byte of a safetensors file's
    data (the high byte of its last float), a digit of a JSON file."""
    if path.suffix == ".json":
        text = path.read_text()
        i = re.search(r"\d", text[text.index(":"):]).start() + text.index(":")
        path.write_text(text[:i] + str((int(text[i]) + 1) % 10) + text[i + 1:])
    else:
        flip_byte(path)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "run"
    return out, run(out)


def same(a, b) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_a_checkpoint_records_the_digest_of_each_file(finished):
    out, _ = finished
    for checkpoint in sorted(out.glob("checkpoint_*")):
        digests = json.loads((checkpoint / DIGESTS).read_text())
        assert digests == {name: hashlib.sha256((checkpoint / name).read_bytes()).hexdigest()
                           for name in (MODEL, OPTIMIZER, STATE)}


@pytest.mark.parametrize("name, named", [(MODEL, MODEL), (OPTIMIZER, OPTIMIZER), (STATE, STATE),
                                         (DIGESTS, MODEL)])  # a changed digest: the file it no longer matches
def test_a_changed_byte_in_any_file_is_refused_naming_the_file(finished, tmp_path, name, named):
    out, _ = finished
    checkpoint = tmp_path / "checkpoint_0008"
    shutil.copytree(out / "checkpoint_0008", checkpoint)
    load_checkpoint(checkpoint)  # undamaged: reads
    damage(checkpoint / name)
    with pytest.raises(ValueError, match=f"'{re.escape(str(checkpoint / named))}': damaged"):
        load_checkpoint(checkpoint)
    (checkpoint / DIGESTS).write_text("{")
    with pytest.raises(ValueError, match=f"'{re.escape(str(checkpoint / DIGESTS))}': damaged .not JSON"):
        load_checkpoint(checkpoint)


@pytest.mark.parametrize("name", [MODEL, OPTIMIZER, STATE])
def test_a_damaged_latest_checkpoint_falls_back_to_the_previous_one_and_ends_the_same(finished, tmp_path, capsys,
                                                                                      name):
    out, weights = finished
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "model", ignore_errors=True)
    damage(copy / "checkpoint_0008" / name)
    capsys.readouterr()
    assert same(run(copy), weights)  # not the damaged checkpoint's model
    captured = capsys.readouterr()
    assert re.search(f"checkpoint_0008 refused: '.*checkpoint_0008/{re.escape(name)}': damaged", captured.err)
    assert "falling back to checkpoint_0006, the latest undamaged checkpoint" in captured.err
    assert "resuming from checkpoint_0006: step 6 of 8" in captured.out
    load_checkpoint(copy / "checkpoint_0008")  # rewritten by the resumed run
    history = [json.loads(line)["step"] for line in (copy / "history.jsonl").read_text().splitlines()]
    assert history == [2, 4, 6, 8]


def test_with_every_checkpoint_damaged_the_run_starts_afresh_saying_so(finished, tmp_path, capsys):
    out, weights = finished
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    for checkpoint in copy.glob("checkpoint_*"):
        damage(checkpoint / MODEL)
    capsys.readouterr()
    assert same(run(copy), weights)
    err = capsys.readouterr().err
    assert re.search(r"no undamaged checkpoint in '.*' \(checkpoint_0008, checkpoint_0006, checkpoint_0004, "
                     r"checkpoint_0002 refused\): starting afresh", err)


def test_a_checkpoint_from_before_digests_is_resumed_unchecked_saying_so(finished, tmp_path, capsys):
    out, weights = finished
    copy = tmp_path / "run"
    shutil.copytree(out, copy)
    (copy / "checkpoint_0008" / DIGESTS).unlink()
    capsys.readouterr()
    assert same(run(copy), weights)
    assert "checkpoint_0008: no digests.json (written before checkpoints recorded digests); resumed unchecked" in \
        capsys.readouterr().err
