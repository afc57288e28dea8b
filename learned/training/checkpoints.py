"""Resumable training checkpoints as safetensors + JSON (the low-level part of
`learned.training.run_directory`).

A checkpoint is a directory ``checkpoint_<epoch>/`` holding ``model.safetensors`` (named
tensors), ``optimizer.safetensors`` (the optimizer's per-parameter state, flattened) and
``state.json`` (epoch, step, history, ...), and ``digests.json``, the sha256 of each of the
three, written last; it is written to a temporary directory and renamed, so a crash leaves the
previous checkpoint intact. `load_checkpoint` checks every file against its digest, so a damaged
checkpoint (a flipped byte, a truncated file) is a ValueError naming the file, never a silently
different model; `learned.training.run_directory.RunDirectory.resume` then falls back to the
previous one. A checkpoint written before digests were recorded (no ``digests.json``) is read
unchecked.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import torch
from safetensors.torch import save_file

from learned.tensor_files import file_sha256, read_tensors

MODEL, OPTIMIZER, STATE, DIGESTS = "model.safetensors", "optimizer.safetensors", "state.json", "digests.json"


def optimizer_tensors(opt: torch.optim.Optimizer) -> dict[str, torch.Tensor]:
    """The optimizer's per-parameter state as flat named tensors (``<index>.<name>``)."""
    out = {}
    for index, state in opt.state_dict()["state"].items():
        for name, value in state.items():
            out[f"{index}.{name}"] = torch.as_tensor(value).detach().cpu().contiguous()
    return out


def load_optimizer(opt: torch.optim.Optimizer, tensors: dict[str, torch.Tensor]) -> None:
    """Restores the state written by `optimizer_tensors` (hyper-parameters stay as built)."""
    sd = opt.state_dict()
    state: dict[int, dict] = {}
    for key, value in tensors.items():
        index, name = key.split(".", 1)
        state.setdefault(int(index), {})[name] = value
    sd["state"] = state
    opt.load_state_dict(sd)


def save_checkpoint(out_dir: Path, epoch: int, tensors: dict[str, torch.Tensor], opt: torch.optim.Optimizer,
                    state: dict) -> Path:
    """Writes ``out_dir/checkpoint_<epoch>/`` atomically and returns it."""
    final = Path(out_dir) / f"checkpoint_{epoch:04d}"
    tmp = Path(out_dir) / f".tmp_checkpoint_{epoch:04d}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    save_file({k: v.detach().cpu().contiguous() for k, v in tensors.items()}, str(tmp / MODEL))
    save_file(optimizer_tensors(opt), str(tmp / OPTIMIZER))
    (tmp / STATE).write_text(json.dumps(state, indent=1))
    (tmp / DIGESTS).write_text(json.dumps({name: file_sha256(tmp / name) for name in (MODEL, OPTIMIZER, STATE)},
                                          indent=1))
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    return final


def checkpoints(out_dir: Path) -> list[Path]:
    """The complete checkpoints in ``out_dir``, oldest first."""
    return sorted(p for p in Path(out_dir).glob("checkpoint_*") if (p / STATE).is_file())


def latest_checkpoint(out_dir: Path) -> Path | None:
    """The newest complete checkpoint in ``out_dir`` (None when there is none)."""
    done = checkpoints(out_dir)
    return done[-1] if done else None


def load_checkpoint(checkpoint: Path) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor], dict]:
    """(model tensors, optimizer tensors, state) of a checkpoint, each file checked against its
    digest; ValueError naming a damaged or unreadable file (FileNotFoundError: a missing one)."""
    digests = _digests(checkpoint)
    state_file = checkpoint / STATE
    data = state_file.read_bytes()
    if digests is not None and hashlib.sha256(data).hexdigest() != digests[STATE]:
        raise ValueError(f"'{state_file}': damaged (its sha256 is not the one recorded in {DIGESTS})")
    try:
        state = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"'{state_file}': not JSON ({e})") from None
    return (read_tensors(checkpoint / MODEL, digests and digests[MODEL]),
            read_tensors(checkpoint / OPTIMIZER, digests and digests[OPTIMIZER]), state)


def _digests(checkpoint: Path) -> dict[str, str] | None:
    """The recorded sha256 of each file (None: a checkpoint from before digests)."""
    path = checkpoint / DIGESTS
    if not path.is_file():
        return None
    try:
        digests = json.loads(path.read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"'{path}': damaged (not JSON: {e})") from None
    names = (MODEL, OPTIMIZER, STATE)
    if not (isinstance(digests, dict) and all(isinstance(digests.get(name), str) for name in names)):
        raise ValueError(f"'{path}': damaged (expected the sha256 of {MODEL}, {OPTIMIZER} and {STATE})")
    return digests
