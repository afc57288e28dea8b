"""Resumable training checkpoints as safetensors + JSON, and the learning-rate schedule the
trainers share.

A checkpoint is a directory ``checkpoint_<epoch>/`` holding ``model.safetensors`` (named
tensors), ``optimizer.safetensors`` (the optimizer's per-parameter state, flattened) and
``state.json`` (epoch, step, history, ...); it is written to a temporary directory and
renamed, so a crash leaves the previous checkpoint intact.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import torch
from torch import nn
from safetensors.torch import load_file, save_file


def cosine_lr(base: float, step: int, total: int, warmup: int) -> float:
    """Linear warm-up over ``warmup`` steps, then cosine decay from ``base`` to 0 at ``total``."""
    if step < warmup:
        return base * (step + 1) / warmup
    return base * 0.5 * (1.0 + math.cos(math.pi * min(1.0, (step - warmup) / max(1, total - warmup))))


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


def load_checkpoint(checkpoint: Path, opt: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict]:
    """(model tensors, state) of a checkpoint; the optimizer state is loaded into ``opt``."""
    load_optimizer(opt, load_file(str(checkpoint / "optimizer.safetensors")))
    return load_file(str(checkpoint / "model.safetensors")), json.loads((checkpoint / "state.json").read_text())


def load_state_checked(module: nn.Module, state: dict, source: str, strict: bool) -> list[str]:
    """Copies `state` into `module`; ValueError listing missing (when strict) or misshaped keys."""
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    misshaped = [f"{k}: checkpoint {tuple(v.shape)}, model {tuple(own[k].shape)}"
                 for k, v in state.items() if k in own and tuple(v.shape) != tuple(own[k].shape)]
    if misshaped:
        raise ValueError(f"checkpoint {source}: {len(misshaped)} misshaped keys: " + "; ".join(misshaped[:5]))
    if strict and missing:
        raise ValueError(f"checkpoint {source}: {len(missing)} missing keys: " + ", ".join(missing[:8]))
    module.load_state_dict({k: v for k, v in state.items() if k in own}, strict=False)
    return missing
