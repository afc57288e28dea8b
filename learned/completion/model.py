"""View completion: the signed distance of an object that one or two depth cameras saw part of,
everywhere around it, the side they never saw included (issue 29).

A camera's cloud holds only the object's near side; the free space of its depth image
(`learned.points.free_space`) says where the object is not, never how far its back reaches.
`ViewCompletion` learns that from the training pool: given a view's cloud in its cloud frame K
(points and normals, as `diagrams.station.cameras.capture_views` gives them) and the unit
directions from K's origin to its cameras (two of them; one view gives its own twice), it
predicts phi(p), the object's signed distance (m, negative inside, within +-``clamp``) at query
points p in K. Its inputs are what a real camera reports; the true object only supervises it
(`learned.training.completion`).

A PointNet++ encoder (`learned.points.pointnet2`, the normals as extra channels) gives the
cloud's set-abstraction centroids, their features and a pooled global feature; per query, an MLP
reads the global feature, the centroid features interpolated at the query, the query's position,
its offset from its nearest cloud point (and which side of that point's tangent plane it lies)
and the camera directions, and gives phi = clamp tanh(.).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from learned.points.ops import gather_points, interpolate, knn
from learned.points.pointnet2 import PointNet2Config, PointNet2Encoder, shared_mlp
from learned.pretrained import SHIPPED_WEIGHTS, PretrainedModel

DEFAULT_WEIGHTS = SHIPPED_WEIGHTS / "view_completion"
CAMERAS = 2  # camera directions the model reads; one view gives its own twice


def _encoder_config() -> PointNet2Config:
    return PointNet2Config(extra_channels=3, centroids=(128, 32), radii=(0.03, 0.06), neighbours=(16, 16),
                           sa_mlps=((32, 32, 64), (64, 64, 128)), global_mlp=(128,), feature_dim=256)


@dataclass
class ViewCompletionConfig:
    """The encoder's sizes, the query MLP's hidden widths, and ``clamp`` (m), the largest
    |phi| it predicts; ``position_scale`` and ``offset_scale`` (m) scale a query's position and
    its offset from the cloud."""

    encoder: PointNet2Config = field(default_factory=_encoder_config)
    hidden: tuple[int, ...] = (256, 256, 128)
    clamp: float = 0.05
    position_scale: float = 0.1
    offset_scale: float = 0.02


def camera_directions(p_KC: np.ndarray) -> np.ndarray:
    """The unit directions (CAMERAS, 3) from K's origin to the cameras at ``p_KC`` (V, 3), V = 1
    or 2 (one camera's direction twice)."""
    p_KC = np.atleast_2d(np.asarray(p_KC, float))
    if len(p_KC) not in (1, CAMERAS) or p_KC.shape[1] != 3:
        raise ValueError(f"view completion: 1 or {CAMERAS} camera positions (V, 3) expected, got {p_KC.shape}")
    norms = np.linalg.norm(p_KC, axis=1, keepdims=True)
    if not np.all(np.isfinite(p_KC)) or np.any(norms < 1e-6):
        raise ValueError("view completion: a camera at the cloud frame's origin or not finite")
    directions = p_KC / norms
    return np.repeat(directions, CAMERAS, axis=0) if len(directions) == 1 else directions


class ViewCompletion(PretrainedModel):
    """forward(points_K, normals_K (B, N, 3), cameras (B, CAMERAS, 3) unit directions, queries
    (B, M, 3) in K) -> phi (B, M), m; `encode` and `decode` split it, so one cloud's encoding
    answers any number of queries."""

    model_name, config_class, default_weights = "view_completion", ViewCompletionConfig, DEFAULT_WEIGHTS

    def __init__(self, config: ViewCompletionConfig | None = None):
        super().__init__()
        self.config = config = config if config is not None else ViewCompletionConfig()
        if config.encoder.extra_channels != 3:
            raise ValueError("ViewCompletionConfig: the encoder reads the normals (extra_channels 3), got "
                             f"{config.encoder.extra_channels}")
        self.encoder = PointNet2Encoder(config.encoder)
        width_in = config.encoder.feature_dim + config.encoder.sa_mlps[-1][-1] + 3 + 3 + 3 + 3 * CAMERAS + 1
        self.query_mlp = nn.Sequential(shared_mlp(width_in, tuple(config.hidden)), nn.Linear(config.hidden[-1], 1))

    def encode(self, points_K: torch.Tensor, normals_K: torch.Tensor, cameras: torch.Tensor) -> tuple:
        """The cloud's encoding: (points, normals, cameras, centroids, their features, the global feature)."""
        centroids, features = self.encoder.local(points_K, normals_K)
        return points_K, normals_K, cameras, centroids, features, self.encoder.pool(centroids, features)

    def decode(self, encoding: tuple, queries: torch.Tensor) -> torch.Tensor:
        """phi (B, M) at queries (B, M, 3) in K, from `encode`'s output."""
        c = self.config
        points, normals, cameras, centroids, features, global_feature = encoding
        _, index = knn(queries, points, 1)
        nearest, normal = gather_points(points, index[..., 0]), gather_points(normals, index[..., 0])
        offset = queries - nearest
        M = queries.shape[1]
        x = torch.cat([global_feature[:, None].expand(-1, M, -1), interpolate(queries, centroids, features),
                       queries / c.position_scale, offset / c.offset_scale, normal,
                       cameras.reshape(len(points), 1, -1).expand(-1, M, -1),
                       (offset * normal).sum(-1, keepdim=True) / c.offset_scale], -1)
        return c.clamp * torch.tanh(self.query_mlp(x)[..., 0])

    def forward(self, points_K, normals_K, cameras, queries) -> torch.Tensor:
        return self.decode(self.encode(points_K, normals_K, cameras), queries)


@functools.lru_cache(maxsize=1)
def shipped_completion() -> ViewCompletion:
    """The shipped weights (``learned/weights/view_completion``), loaded once per process, in eval mode."""
    return ViewCompletion.from_pretrained().eval()
