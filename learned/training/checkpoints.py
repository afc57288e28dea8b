"""Resumable training checkpoints as safetensors + JSON (the low-level part of
`learned.training.run_directory`).

A checkpoint is a directory ``checkpoint_<epoch>/`` holding ``model.safetensors`` (named
tensors), ``optimizer.safetensors`` (the optimizer's per-parameter state, flattened) and
``state.json`` (epoch, step, history, ...); it is written to a temporary directory and
renamed, so a crash leaves the previous checkpoint intact.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import torch
from safetensors.torch import save_file

from learned.tensor_files import read_tensors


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
    save_file({k: v.detach().cpu().contiguous() for k, v in tensors.items()}, str(tmp / "model.safetensors"))
    save_file(optimizer_tensors(opt), str(tmp / "optimizer.safetensors"))
    (tmp / "state.json").write_text(json.dumps(state, indent=1))
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    return final


def latest_checkpoint(out_dir: Path) -> Path | None:
    """The newest complete checkpoint in ``out_dir`` (None when there is none)."""
    done = sorted(p for p in Path(out_dir).glob("checkpoint_*") if (p / "state.json").is_file())
    return done[-1] if done else None


def load_checkpoint(checkpoint: Path) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor], dict]:
    """(model tensors, optimizer tensors, state) of a checkpoint; ValueError naming a bad file."""
    state_file = checkpoint / "state.json"
    try:
        state = json.loads(state_file.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"'{state_file}': not JSON ({e})") from None
    return read_tensors(checkpoint / "model.safetensors"), read_tensors(checkpoint / "optimizer.safetensors"), state
