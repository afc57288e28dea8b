"""PointNet++ (Qi et al. 2017) single-scale-grouping encoder: a global object feature c_P (paper II-C).

Each set-abstraction (SA) level picks centroids by farthest-point sampling, groups the nearest
`neighbours` points within `radius` of each (`learned.points.ops.ball_query`), and runs a shared
MLP (Linear -> LayerNorm -> ReLU) on [offset / radius, features] of every neighbour, max-pooled
over the group. A global SA runs a shared MLP on [centroid / coordinate_scale, features] of the
last level's centroids, max-pooled over them, to c_P (B, feature_dim).

Points are in metres in the object frame O (centred at the COM). LayerNorm, not BatchNorm, keeps
one cloud's feature independent of the rest of the batch and the same in train and eval mode.
Without a generator FPS starts at the point farthest from the cloud's mean, so the encoder is
deterministic and, up to distance ties, invariant to the order of the points; a generator draws
random FPS starts (training augmentation).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from learned.points.ops import ball_query, farthest_point_sample, gather_points


@dataclass
class PointNet2Config:
    """Encoder sizes; one entry of `centroids`, `radii` (m), `neighbours`, `sa_mlps` per SA level."""

    extra_channels: int = 0  # per-point input channels beside xyz (1 for the Where2Grasp score)
    centroids: tuple[int, ...] = (256, 64)
    radii: tuple[float, ...] = (0.02, 0.05)
    neighbours: tuple[int, ...] = (32, 32)
    sa_mlps: tuple[tuple[int, ...], ...] = ((32, 32, 64), (64, 64, 128))
    global_mlp: tuple[int, ...] = (128,)  # hidden widths of the global SA; its last layer is feature_dim wide
    feature_dim: int = 256
    coordinate_scale: float = 0.1  # m; centroid positions are divided by it before the global SA

    def __post_init__(self):
        levels = {len(self.centroids), len(self.radii), len(self.neighbours), len(self.sa_mlps)}
        if len(levels) != 1:
            raise ValueError(f"PointNet2Config: centroids {self.centroids}, radii {self.radii}, neighbours "
                             f"{self.neighbours} and sa_mlps {self.sa_mlps} must have one entry per SA level")
        if self.extra_channels < 0:
            raise ValueError(f"PointNet2Config: extra_channels = {self.extra_channels} is negative")


def shared_mlp(width_in: int, widths: tuple[int, ...]) -> nn.Sequential:
    """Linear -> LayerNorm -> ReLU for each width, applied to the last dimension."""
    layers = []
    for w in widths:
        layers += [nn.Linear(width_in, w), nn.LayerNorm(w), nn.ReLU(inplace=True)]
        width_in = w
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """One SSG level: points (B, N, 3), features (B, N, C) -> centroids (B, M, 3), features (B, M, widths[-1])."""

    def __init__(self, centroids: int, radius: float, neighbours: int, channels_in: int, widths: tuple[int, ...]):
        super().__init__()
        self.centroids, self.radius, self.neighbours = centroids, radius, neighbours
        self.mlp = shared_mlp(3 + channels_in, widths)

    def forward(self, p: torch.Tensor, features: torch.Tensor,
                generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        start = None if generator is not None else (p - p.mean(1, keepdim=True)).square().sum(-1).argmax(1)
        centres = gather_points(p, farthest_point_sample(p, self.centroids, generator, start))
        index = ball_query(centres, p, self.radius, self.neighbours)  # (B, M, k)
        offsets = (gather_points(p, index) - centres[:, :, None]) / self.radius
        x = torch.cat([offsets, gather_points(features, index)], dim=-1)
        return centres, self.mlp(x).max(dim=2).values


class PointNet2Encoder(nn.Module):
    """forward(points (B, N, 3) in O, metres; extra (B, N, extra_channels) or None) -> c_P (B, feature_dim)."""

    def __init__(self, config: PointNet2Config | None = None):
        super().__init__()
        self.config = config = config if config is not None else PointNet2Config()
        levels, channels = [], config.extra_channels
        for m, r, k, widths in zip(config.centroids, config.radii, config.neighbours, config.sa_mlps):
            levels.append(SetAbstraction(m, r, k, channels, tuple(widths)))
            channels = widths[-1]
        self.levels = nn.ModuleList(levels)
        self.global_mlp = shared_mlp(3 + channels, (*config.global_mlp, config.feature_dim))

    @property
    def feature_dim(self) -> int:
        return self.config.feature_dim

    def forward(self, points: torch.Tensor, extra: torch.Tensor | None = None,
                generator: torch.Generator | None = None) -> torch.Tensor:
        """The global feature (B, feature_dim); `generator` draws random FPS starts (else deterministic)."""
        return self.pool(*self.local(points, extra, generator))

    def local(self, points: torch.Tensor, extra: torch.Tensor | None = None,
              generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """The SA levels: (centroids (B, M, 3) in O, features (B, M, C)). They see only offsets
        between points, so translating the cloud translates the centroids and nothing else."""
        c = self.config
        if points.ndim != 3 or points.shape[-1] != 3:
            raise ValueError(f"PointNet2Encoder: points must be (B, N, 3), got {tuple(points.shape)}")
        B, N, _ = points.shape
        if N < max(c.centroids[0], c.neighbours[0]):
            raise ValueError(f"PointNet2Encoder: {N} points, fewer than the first level's {c.centroids[0]} "
                             f"centroids or {c.neighbours[0]} neighbours")
        if extra is None:
            if c.extra_channels:
                raise ValueError(f"PointNet2Encoder: extra channels (B, N, {c.extra_channels}) expected, got None")
            extra = points.new_zeros(B, N, 0)
        elif tuple(extra.shape) != (B, N, c.extra_channels):
            raise ValueError(f"PointNet2Encoder: extra must be (B, N, extra_channels) = {(B, N, c.extra_channels)} "
                             f"for points {tuple(points.shape)}, got {tuple(extra.shape)}")
        p, features = points, extra
        for level in self.levels:
            p, features = level(p, features, generator)
        return p, features

    def pool(self, centroids: torch.Tensor, features: torch.Tensor, origin: torch.Tensor | None = None) -> torch.Tensor:
        """The global SA: c_P (B, feature_dim) from `local`'s output, with the centroids taken
        relative to ``origin`` (B, 3) when given: ``pool(*local(p), origin=x)`` is the feature
        of the cloud re-centred at x, ``forward(p - x)``, without re-running the SA levels."""
        if origin is not None:
            centroids = centroids - origin[:, None, :]
        x = torch.cat([centroids / self.config.coordinate_scale, features], dim=-1)
        return self.global_mlp(x).max(dim=1).values
