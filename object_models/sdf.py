"""Signed distance grids: exact distances on a regular grid (libigl), trilinear queries."""

from dataclasses import dataclass
from pathlib import Path

import igl
import numpy as np
import trimesh

SDF_MARGIN = 0.02  # m, added to the mesh AABB on every side
SDF_SPACING = 0.0025  # m, the finest spacing
SDF_MAX_POINTS = 64  # grid points per axis at most; coarser spacing for large objects


@dataclass(frozen=True, eq=False)
class SdfGrid:
    """Signed distance to the surface (negative inside) sampled at p_OGo + spacing * (i, j, k)."""

    p_OGo: np.ndarray  # (3,) position of the grid origin Go (the corner point (0,0,0)) in O
    spacing: float  # m
    values: np.ndarray  # (nx, ny, nz) float32

    @classmethod
    def from_mesh(cls, mesh: trimesh.Trimesh) -> "SdfGrid":
        """Exact signed distances of a watertight mesh (libigl: AABB tree, winding-number sign)."""
        lo = mesh.bounds[0] - SDF_MARGIN
        size = mesh.bounds[1] + SDF_MARGIN - lo
        spacing = max(SDF_SPACING, float(size.max()) / (SDF_MAX_POINTS - 1))
        shape = np.ceil(size / spacing).astype(int) + 1
        axes = [lo[i] + spacing * np.arange(shape[i]) for i in range(3)]
        p_OQ = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        distance = signed_distance(mesh, p_OQ)
        return cls(lo, spacing, distance.reshape(shape).astype(np.float32))

    def query(self, p_OQ: np.ndarray) -> np.ndarray:
        """Trilinear signed distance at points (N,3) in O.

        A point outside the grid gets sqrt(d^2 + s^2) with d its distance to the grid box
        and s the (positive) value at its projection onto the box: a lower bound on its
        true distance, since the box contains the object.
        """
        p_OQ = np.asarray(p_OQ, dtype=float).reshape(-1, 3)
        shape = np.array(self.values.shape)
        u = (p_OQ - self.p_OGo) / self.spacing
        u_in = np.clip(u, 0.0, shape - 1)
        i0 = np.minimum(np.floor(u_in).astype(int), shape - 2)
        t = u_in - i0
        v = self.values
        value = np.zeros(len(p_OQ))
        for dx in (0, 1):
            wx = t[:, 0] if dx else 1.0 - t[:, 0]
            for dy in (0, 1):
                wy = t[:, 1] if dy else 1.0 - t[:, 1]
                for dz in (0, 1):
                    wz = t[:, 2] if dz else 1.0 - t[:, 2]
                    value += wx * wy * wz * v[i0[:, 0] + dx, i0[:, 1] + dy, i0[:, 2] + dz]
        outside = np.linalg.norm(u - u_in, axis=1) * self.spacing
        return np.where(outside > 0.0, np.hypot(outside, np.maximum(value, 0.0)), value)

    def save(self, path: Path) -> None:
        with open(path, "wb") as f:
            np.savez(f, p_OGo=self.p_OGo, spacing=self.spacing, values=self.values)

    @classmethod
    def load(cls, path: Path) -> "SdfGrid":
        with np.load(path) as data:
            return cls(data["p_OGo"], float(data["spacing"]), data["values"])


def signed_distance(mesh: trimesh.Trimesh, p_OQ: np.ndarray) -> np.ndarray:
    """Exact signed distance (negative inside) from points (N,3) to a watertight mesh."""
    distance, _, _, _ = igl.signed_distance(
        np.ascontiguousarray(p_OQ, dtype=np.float64),
        np.ascontiguousarray(mesh.vertices, dtype=np.float64),
        np.ascontiguousarray(mesh.faces, dtype=np.int64),
        sign_type=igl.SIGNED_DISTANCE_TYPE_FAST_WINDING_NUMBER,
    )
    return distance
