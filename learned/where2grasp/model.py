"""Where2Grasp: the per-point palm-anchor quality field s_i in [0, 1] (paper II-B).

Point-MAE encoder -> feature propagation (3-NN inverse-distance interpolation from the group
centres to every point, concatenated with the pooled global feature and an embedding of the
point's position and its offset from the nearest centre)
-> MLP -> sigmoid. Anchors are drawn with Pr(i) proportional to exp(beta s_i).
Weights: `save_pretrained` / `from_pretrained` (`learned.pretrained`); the public Point-MAE
ShapeNet checkpoint layout loads with `load_point_mae_checkpoint`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from learned.points.ops import gather_points, interpolate, knn, repeated_index
from learned.points.point_mae import PointMAEConfig, PointMAEEncoder
from learned.pretrained import SHIPPED_WEIGHTS, PretrainedModel
from learned.tensor_files import load_state_checked

DEFAULT_WEIGHTS = SHIPPED_WEIGHTS / "where2grasp"


@dataclass
class Where2GraspConfig:
    encoder: PointMAEConfig = field(default_factory=PointMAEConfig)
    point_width: int = 64  # embedding of each point's (scaled) position and offset from its nearest centre
    head_hidden: tuple[int, ...] = (128, 64)


def check_points(points, name: str = "points") -> torch.Tensor:
    """A float tensor (B, N, 3) from a cloud (N, 3) or (B, N, 3); ValueError naming the problem."""
    t = torch.as_tensor(points) if not isinstance(points, torch.Tensor) else points
    if t.ndim == 2:
        t = t[None]
    if t.ndim != 3 or t.shape[-1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3) or (B, N, 3), got {tuple(np.shape(points))}")
    if t.shape[0] == 0 or t.shape[1] == 0:
        raise ValueError(f"{name}: empty point cloud (shape {tuple(t.shape)})")
    if not t.is_floating_point():
        t = t.double()
    bad = int((~torch.isfinite(t)).sum())
    if bad:
        raise ValueError(f"{name}: {bad} non-finite coordinates (NaN or inf)")
    return t


class Where2Grasp(PretrainedModel):
    """Per-point palm-anchor scores: forward(points (B, N, 3) in O, metres) -> s (B, N) in [0, 1]."""

    model_name, config_class, default_weights = "where2grasp", Where2GraspConfig, DEFAULT_WEIGHTS

    def __init__(self, config: Where2GraspConfig | None = None):
        super().__init__()
        self.config = config = config if config is not None else Where2GraspConfig()
        c = config.encoder
        self.encoder = PointMAEEncoder(c)
        self.point_embed = nn.Sequential(nn.Linear(6, config.point_width), nn.GELU(),
                                         nn.Linear(config.point_width, config.point_width))
        layers, width = [], c.width * 3 + config.point_width  # interpolated, global max, global mean, point
        for h in config.head_hidden:
            layers += [nn.Linear(width, h), nn.LayerNorm(h), nn.GELU()]
            width = h
        self.head = nn.Sequential(*layers, nn.Linear(width, 1))

    @property
    def min_points(self) -> int:
        return max(self.config.encoder.num_groups, self.config.encoder.group_size)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        points = check_points(points)
        if points.shape[1] < self.min_points:
            raise ValueError(f"points: {points.shape[1]} points, fewer than the {self.min_points} the encoder groups")
        param = next(self.parameters())
        points = points.to(param.device, param.dtype)
        tokens, centres = self.encoder(points)
        scale = self.config.encoder.input_scale
        p, c = points * scale, centres * scale
        local = interpolate(p, c, tokens, k=3)
        nearest = gather_points(c, knn(p, c, 1)[1][..., 0])
        N = points.shape[1]
        glob = torch.cat([tokens.max(1).values, tokens.mean(1)], dim=-1)[:, None].expand(-1, N, -1)
        x = torch.cat([local, glob, self.point_embed(torch.cat([p, p - nearest], dim=-1))], dim=-1)
        return torch.sigmoid(self.head(x)[..., 0])

    @torch.no_grad()
    def predict(self, points_O) -> np.ndarray:
        """Scores (N,) of one cloud (N, 3) (or (B, N) of a batch), in eval mode, as numpy. A cloud
        of fewer than `min_points` is scored with its points repeated up to that number
        (`repeated_index`, as the diffusion model sees it); a point's score reads only where it
        is, so each copy scores alike."""
        points = check_points(points_O)
        count = points.shape[1]
        if count < self.min_points:
            points = points[:, repeated_index(count, self.min_points, points.device)]
        was = self.training
        self.eval()
        try:
            s = self(points)[:, :count].cpu().numpy().astype(float)
        finally:
            self.train(was)
        return s[0] if np.ndim(points_O) == 2 else s


def point_mae_state(checkpoint: dict, source: str = "checkpoint") -> dict[str, torch.Tensor]:
    """The encoder tensors of a Point-MAE checkpoint dict: `base_model` (or the dict itself),
    prefixes `module.` then `MAE_encoder.` / `base_model.` stripped; other keys dropped."""
    if not isinstance(checkpoint, dict):
        raise ValueError(f"{source}: expected a dict, got {type(checkpoint).__name__}")
    base = checkpoint.get("base_model", checkpoint)
    if not isinstance(base, dict):
        raise ValueError(f"{source}: 'base_model' is a {type(base).__name__}, not a state dict")
    out = {}
    for key, value in base.items():
        key = key.removeprefix("module.")
        for prefix in ("MAE_encoder.", "base_model."):
            if key.startswith(prefix):
                if not isinstance(value, torch.Tensor):
                    raise ValueError(f"{source}: key '{key}' is a {type(value).__name__}, not a tensor")
                out[key[len(prefix):]] = value
    if not out:
        raise ValueError(f"{source}: no keys under 'MAE_encoder.' or 'base_model.' (is it a Point-MAE checkpoint?)")
    return out


def load_point_mae_checkpoint(model: Where2Grasp | PointMAEEncoder, path) -> None:
    """Loads a public Point-MAE checkpoint (torch.load, weights_only=True) into the encoder.

    Every encoder tensor must be present with the encoder's shape (ValueError listing the
    missing or misshaped keys); decoder and classification-head keys are ignored.
    """
    encoder = model.encoder if isinstance(model, Where2Grasp) else model
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Point-MAE checkpoint '{path}': no such file")
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # unpickling refused or a corrupt file
        raise ValueError(f"Point-MAE checkpoint '{path}': cannot be read with weights_only=True ({e})") from e
    state = point_mae_state(checkpoint, f"Point-MAE checkpoint '{path}'")
    load_state_checked(encoder, state, f"'{path}'", strict=True, allow_unexpected=True)


def anchor_probabilities(s, beta: float = 10.0) -> torch.Tensor:
    """Pr(i) = exp(beta s_i) / sum_j exp(beta s_j) over the last axis."""
    s = torch.as_tensor(s, dtype=torch.float64)
    if s.ndim == 0 or s.shape[-1] == 0:
        raise ValueError(f"anchor_probabilities: s must have at least one point, got shape {tuple(s.shape)}")
    if not torch.isfinite(s).all():
        raise ValueError("anchor_probabilities: s has non-finite scores")
    return torch.softmax(beta * s, dim=-1)


def sample_anchors(s, beta: float = 10.0, k: int = 8, generator: torch.Generator | None = None,
                   replacement: bool = False) -> torch.Tensor:
    """k point indices drawn with Pr(i) ∝ exp(beta s_i) (without replacement unless asked), (k,) or (B, k)."""
    p = anchor_probabilities(s, beta)
    if not replacement and k > p.shape[-1]:
        raise ValueError(f"sample_anchors: k = {k} exceeds the {p.shape[-1]} points (use replacement=True)")
    flat = p.reshape(-1, p.shape[-1])
    index = torch.multinomial(flat, k, replacement=replacement, generator=generator)
    return index.reshape(*p.shape[:-1], k)
