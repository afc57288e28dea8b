"""The denoiser: a FiLM-conditioned residual MLP predicting the clean sample, x0_hat = f(x_t, t, c) (paper II-C).

    e = MLP([sinusoidal(t), c])                                   shared conditioning embedding
    h = Linear(x_t)
    h = h + Linear(dropout(act(FiLM_k(norm(Linear(h)), e))))      for each of the `blocks` blocks
    x0_hat = Linear(act(norm(h)))

with FiLM_k(h, e) = h (1 + scale_k(e)) + shift_k(e). The last Linear of each block starts at zero,
so every block starts as the identity. The null condition of classifier-free guidance is c = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn


@dataclass
class DenoiserConfig:
    data_dim: int = 29  # D of x (29 for a grasp q, 3 for a palm position)
    cond_dim: int = 256  # C of the condition c (0: unconditional)
    width: int = 512
    blocks: int = 4
    time_embed_dim: int = 128  # sinusoidal embedding of the integer timestep (even)
    dropout: float = 0.0  # inside each residual block

    def __post_init__(self):
        if self.time_embed_dim % 2:
            raise ValueError(f"DenoiserConfig: time_embed_dim = {self.time_embed_dim} must be even")
        if min(self.data_dim, self.width, self.blocks) < 1 or self.cond_dim < 0:
            raise ValueError(f"DenoiserConfig: data_dim {self.data_dim}, width {self.width} and blocks "
                             f"{self.blocks} must be >= 1 and cond_dim {self.cond_dim} >= 0")


def sinusoidal_embedding(t: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """[sin(t w_i), cos(t w_i)] (B, dim) of timesteps t (B,), with w_i = max_period^(-i / (dim/2)), i < dim/2."""
    half = dim // 2
    w = torch.exp(-math.log(max_period) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
    angle = t.float()[:, None] * w[None]
    return torch.cat([angle.sin(), angle.cos()], dim=-1)


class FiLMBlock(nn.Module):
    """h (B, W), embedding e (B, W) -> h + Linear(dropout(act(FiLM(norm(Linear(h)), e))))."""

    def __init__(self, width: int, dropout: float):
        super().__init__()
        self.fc1 = nn.Linear(width, width)
        self.norm = nn.LayerNorm(width, elementwise_affine=False)
        self.film = nn.Linear(width, 2 * width)
        self.act = nn.SiLU()
        self.dropout = nn.Dropout(dropout)
        self.fc2 = nn.Linear(width, width)
        nn.init.zeros_(self.fc2.weight)
        nn.init.zeros_(self.fc2.bias)

    def forward(self, h: torch.Tensor, e: torch.Tensor) -> torch.Tensor:
        scale, shift = self.film(e).chunk(2, dim=-1)
        y = self.norm(self.fc1(h)) * (1 + scale) + shift
        return h + self.fc2(self.dropout(self.act(y)))


class Denoiser(nn.Module):
    """forward(x_t (B, D), t (B,) integer timesteps, c (B, C)) -> x0_hat (B, D)."""

    def __init__(self, config: DenoiserConfig | None = None):
        super().__init__()
        self.config = c = config if config is not None else DenoiserConfig()
        self.cond_mlp = nn.Sequential(nn.Linear(c.time_embed_dim + c.cond_dim, c.width), nn.SiLU(),
                                      nn.Linear(c.width, c.width), nn.SiLU())
        self.input = nn.Linear(c.data_dim, c.width)
        self.blocks = nn.ModuleList([FiLMBlock(c.width, c.dropout) for _ in range(c.blocks)])
        self.head = nn.Sequential(nn.LayerNorm(c.width), nn.SiLU(), nn.Linear(c.width, c.data_dim))

    @property
    def data_dim(self) -> int:
        return self.config.data_dim

    @property
    def cond_dim(self) -> int:
        return self.config.cond_dim

    def forward(self, x_t: torch.Tensor, t: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        B, D, C = x_t.shape[0], self.config.data_dim, self.config.cond_dim
        if tuple(x_t.shape) != (B, D) or tuple(t.shape) != (B,) or tuple(c.shape) != (B, C):
            raise ValueError(f"Denoiser: expected x_t (B, {D}), t (B,), c (B, {C}); got x_t {tuple(x_t.shape)}, "
                             f"t {tuple(t.shape)}, c {tuple(c.shape)}")
        temb = sinusoidal_embedding(t, self.config.time_embed_dim).to(x_t.dtype)
        e = self.cond_mlp(torch.cat([temb, c], dim=-1))
        h = self.input(x_t)
        for block in self.blocks:
            h = block(h, e)
        return self.head(h)
