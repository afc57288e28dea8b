"""SDF grids in torch: batched trilinear queries (and normals) with `grid_sample`, on any device.

The same numbers as `SdfGrid.query`, including its rule for points outside the grid: the
conservative distance sqrt(d^2 + max(s, 0)^2), d the distance to the grid box and s the value
at the point's projection onto it. `grid_sample` reads a volume (D, H, W) with the last
coordinate of its sampling grid as (x, y, z) = (W, H, D); an `SdfGrid`'s values (nx, ny, nz)
are therefore stored permuted to (nz, ny, nx), so that sampling coordinate (x, y, z) is grid
index (i, j, k).
"""

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from object_models.sdf import SdfGrid

# The centre and its six neighbours one spacing away: +x, +y, +z, -x, -y, -z.
_STENCIL = torch.cat([torch.zeros(1, 3), torch.eye(3), -torch.eye(3)]).double()


class TorchSdf:
    """Signed distance grids as tensors, G of them; a query takes B point sets, in the frame O
    of their object. `from_grid` builds one grid (G = 1) that answers any number B of
    environments; `TorchSdfBatch.from_grids` one grid per environment (B = G).

    Built with `dtype` (default float32) on `device` (default: CPU); a query on another device
    or dtype moves the grids to match its points (build them where they are used to avoid it).
    """

    def __init__(self, volumes: torch.Tensor, p_OGo: torch.Tensor, spacing: torch.Tensor, shape: torch.Tensor):
        """volumes (G, 1, nz, ny, nx), padded to a common shape by repeating edges; p_OGo (G, 3)
        the grid origins in O; spacing (G,); shape (G, 3) each grid's own (nx, ny, nz)."""
        self.volumes = volumes
        padded = volumes.new_tensor(volumes.shape[:1:-1])  # (nx, ny, nz) of the padded volumes
        # Per grid, shaped to broadcast against points (B, N, M, 3):
        self._spacing = spacing[:, None, None, None]
        self._lo = p_OGo[:, None, None, :]  # the grid box's corners in O
        self._hi = self._lo + (shape[:, None, None, :] - 1) * self._spacing
        self._scale = 2.0 / ((padded - 1) * self._spacing)  # metres to grid_sample's [-1, 1]

    @classmethod
    def from_grid(cls, grid: SdfGrid | None, device=None, dtype: torch.dtype = torch.float32,
                  name: str = "object") -> "TorchSdf":
        """One object's grid; `name` (its id) is for the error when `grid` is None."""
        return cls(*_stack([grid], [name], device, dtype))

    @property
    def num_grids(self) -> int:
        return self.volumes.shape[0]

    def query(self, p_OQ: torch.Tensor) -> torch.Tensor:
        """Signed distance phi (B, N) at points p_OQ (B, N, 3) in each object's frame O."""
        self._check(p_OQ)
        return self._sample(p_OQ[..., None, :]).squeeze(-1)

    def gradient(self, p_OQ: torch.Tensor) -> torch.Tensor:
        """(B, N, 3) central differences of `query`, one grid spacing either side."""
        return self.query_and_gradient(p_OQ)[1]

    def normal(self, p_OQ: torch.Tensor) -> torch.Tensor:
        """(B, N, 3) unit outward surface normals: the normalised gradient (zero where it is)."""
        return F.normalize(self.gradient(p_OQ), dim=-1)

    def query_and_gradient(self, p_OQ: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(phi (B, N), gradient (B, N, 3)), all from one `grid_sample` call."""
        self._check(p_OQ)
        spacing = self._spacing.to(p_OQ)  # (G, 1, 1, 1)
        values = self._sample(p_OQ[..., None, :] + _STENCIL.to(p_OQ) * spacing)  # (B, N, 7)
        gradient = (values[..., 1:4] - values[..., 4:7]) / (2 * spacing[..., 0])
        return values[..., 0], gradient

    def _check(self, p_OQ: torch.Tensor) -> None:
        if p_OQ.ndim != 3 or p_OQ.shape[-1] != 3:
            raise ValueError(f"p_OQ: expected shape (B, N, 3), got {tuple(p_OQ.shape)}")
        if self.num_grids not in (1, p_OQ.shape[0]):
            raise ValueError(f"p_OQ: a batch of {p_OQ.shape[0]} point sets for {self.num_grids} SDF grids")

    def _sample(self, p_OQ: torch.Tensor) -> torch.Tensor:
        """Values at p_OQ (B, N, M, 3), with the out-of-grid rule: (B, N, M)."""
        B, N, M, _ = p_OQ.shape
        lo, hi, scale = (c.to(p_OQ) for c in (self._lo, self._hi, self._scale))
        p_in = torch.clamp(p_OQ, min=lo, max=hi)  # the projection onto the grid box
        coords = (p_in - lo) * scale - 1.0
        # grid_sample wants (G, D_out, H_out, W_out, 3); one shared grid samples all B at once.
        coords = coords.reshape(1, 1, 1, -1, 3) if self.num_grids == 1 else coords.reshape(B, 1, 1, -1, 3)
        value = F.grid_sample(self.volumes.to(p_OQ), coords, mode="bilinear", padding_mode="border",
                              align_corners=True).reshape(B, N, M)
        outside = torch.linalg.vector_norm(p_OQ - p_in, dim=-1)
        is_outside = outside > 0.0
        # hypot's gradient at (0, 0) is NaN, which would leak through the where into points inside.
        safe = torch.where(is_outside, outside, torch.ones_like(outside))
        return torch.where(is_outside, torch.hypot(safe, torch.clamp(value, min=0.0)), value)


class TorchSdfBatch(TorchSdf):
    """One grid per environment (G = B): object g answers the queries of batch element g."""

    @classmethod
    def from_grids(cls, grids: Sequence[SdfGrid | None], device=None, dtype: torch.dtype = torch.float32,
                   names: Sequence[str] | None = None) -> "TorchSdfBatch":
        """Several objects' grids, edge-padded to their largest extent per axis; `names`
        (their ids) are for the error when one is None."""
        names = list(names) if names is not None else [f"#{i}" for i in range(len(grids))]
        return cls(*_stack(list(grids), names, device, dtype))


def _stack(grids: list, names: list[str], device, dtype):
    """(volumes, p_OGo, spacing, shape) tensors of `grids`, checked and edge-padded."""
    if len(names) != len(grids):
        raise ValueError(f"TorchSdf: {len(grids)} grids but {len(names)} names")
    if not grids:
        raise ValueError("TorchSdf: no grids given")
    for grid, name in zip(grids, names):
        if grid is None:
            raise ValueError(f"object '{name}': has no SDF grid (process the object to make one)")
        if grid.values.ndim != 3 or min(grid.values.shape) < 2:
            raise ValueError(f"object '{name}': SDF grid values must be (nx, ny, nz) with every axis "
                             f">= 2, got shape {grid.values.shape}")
    shapes = np.array([g.values.shape for g in grids])
    largest = shapes.max(axis=0)
    volumes = np.stack([np.pad(g.values, [(0, int(n - m)) for n, m in zip(largest, g.values.shape)], mode="edge")
                        for g in grids]).transpose(0, 3, 2, 1)[:, None]

    def as_tensor(a):
        return torch.as_tensor(np.ascontiguousarray(a), dtype=dtype, device=device)

    return (as_tensor(volumes), as_tensor(np.stack([g.p_OGo for g in grids])),
            as_tensor([g.spacing for g in grids]), as_tensor(shapes))
