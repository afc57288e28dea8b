"""The one optimiser of every trainer: AdamW with a linear warm-up and a cosine decay of the
learning rate, gradients clipped by norm. Every trainer's config nests an `OptimConfig` as
``optim`` (its own defaults where a model wants others), and every optimiser step of every
trainer is `optimizer_step`."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch


@dataclass
class OptimConfig:
    """``lr`` the peak learning rate (each parameter group's ``base_lr`` scales it), reached
    after ``warmup_steps`` and decayed to 0 along a cosine; AdamW's ``weight_decay``; the
    gradients' norm clipped to ``grad_clip``."""

    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    grad_clip: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"optim.lr: must be a positive number, got {self.lr}")
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ValueError(f"optim.weight_decay: must be a number >= 0, got {self.weight_decay}")
        if self.warmup_steps < 0:
            raise ValueError(f"optim.warmup_steps: must be >= 0, got {self.warmup_steps}")
        if not (math.isfinite(self.grad_clip) and self.grad_clip > 0):
            raise ValueError(f"optim.grad_clip: must be a positive number, got {self.grad_clip}")


def cosine_lr(base: float, step: int, total: int, warmup: int) -> float:
    """Linear warm-up over ``warmup`` steps, then cosine decay from ``base`` to 0 at ``total``."""
    if step < warmup:
        return base * (step + 1) / warmup
    return base * 0.5 * (1.0 + math.cos(math.pi * min(1.0, (step - warmup) / max(1, total - warmup))))


def make_optimizer(groups, optim: OptimConfig) -> torch.optim.AdamW:
    """AdamW over ``groups``: parameters (one group at ``optim.lr``) or a list of
    ``{"params": [...], "lr": peak}`` groups (``lr`` left out: ``optim.lr``); each group's
    peak is kept as its ``base_lr`` for `optimizer_step`."""
    groups = list(groups)
    if not (groups and isinstance(groups[0], dict)):
        groups = [{"params": groups}]
    groups = [{"params": list(g["params"]), "lr": g.get("lr", optim.lr), "base_lr": g.get("lr", optim.lr)}
              for g in groups]
    return torch.optim.AdamW(groups, weight_decay=optim.weight_decay)


def optimizer_step(opt: torch.optim.Optimizer, optim: OptimConfig, step: int, total: int,
                   compute: Callable[[], dict[str, float]]) -> dict[str, float]:
    """Step ``step`` of ``total``: sets each group's learning rate (`cosine_lr` of its
    ``base_lr``), zeroes the gradients, calls ``compute()`` (it computes the losses, fills the
    gradients and returns each term's value), clips the gradients and steps; returns the terms."""
    for group in opt.param_groups:
        group["lr"] = cosine_lr(group["base_lr"], step, total, optim.warmup_steps)
    opt.zero_grad(set_to_none=True)
    terms = compute()
    torch.nn.utils.clip_grad_norm_([p for g in opt.param_groups for p in g["params"]], optim.grad_clip)
    opt.step()
    return terms
