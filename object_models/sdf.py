"""Signed distance grids: exact distances on a regular grid (libigl), trilinear queries.

Accuracy: trilinear interpolation of an exact SDF is exact where the field is linear (beside
a face) and errs across its kinks (sharp edges, thin walls, the medial axis of thin parts) by
about half a spacing, up to 0.7 spacing at the axis of a thin rod. At SDF_SPACING = 1.25 mm
the grid is within 1 mm (0.65 mm measured) of the exact distance for points within
SDF_EXACT_BAND = 1 cm of the surface (tests/object_models/test_sdf_accuracy.py). The grid
box is the mesh AABB plus SDF_MARGIN; a box over 15.9 cm (SDF_MAX_POINTS - 1 spacings) gets
the coarser spacing size / 127, so at most 128^3 float32 = 8 MiB, and errs in proportion.
"""

from dataclasses import dataclass
from pathlib import Path

import igl
import numpy as np
import trimesh

SDF_MARGIN = 0.02  # m, added to the mesh AABB on every side
SDF_SPACING = 0.00125  # m, the finest spacing
SDF_MAX_POINTS = 128  # grid points per axis at most; coarser spacing for large objects
SDF_EXACT_BAND = 0.01  # m: every node that a query within this distance of the surface reads is exact
_CORNER_OFFSETS = np.array([(dx, dy, dz) for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)])  # a cell's 8 corners


@dataclass(frozen=True, eq=False)
class SdfGrid:
    """Signed distance to the surface (negative inside) sampled at p_OGo + spacing * (i, j, k)."""

    p_OGo: np.ndarray  # (3,) position of the grid origin Go (the corner point (0,0,0)) in O
    spacing: float  # m
    values: np.ndarray  # (nx, ny, nz) float32

    @classmethod
    def from_mesh(cls, mesh: trimesh.Trimesh) -> "SdfGrid":
        """Signed distances of a watertight mesh (libigl: AABB tree, exact distances).

        Every other node (a grid of twice the spacing) gets its exact value; a node between
        them gets its exact value if a query point within SDF_EXACT_BAND of the surface can
        read it, and otherwise the trilinear value of that coarse grid, which is within one
        cell diagonal (sqrt(3) spacings) of the exact value.
        """
        lo = mesh.bounds[0] - SDF_MARGIN
        size = mesh.bounds[1] + SDF_MARGIN - lo
        spacing = max(SDF_SPACING, float(size.max()) / (SDF_MAX_POINTS - 1))
        shape = np.ceil(size / spacing).astype(int) + 1
        unreliable = _unreliable_normal_faces(mesh)
        coarse_shape = (shape + 2) // 2  # the even nodes, up to one past the last node
        axes = [lo[i] + 2 * spacing * np.arange(coarse_shape[i]) for i in range(3)]
        p_OQ = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        values = _upsample(_grid_signed_distance(mesh, p_OQ, unreliable).reshape(coarse_shape))
        values = values[: shape[0], : shape[1], : shape[2]]
        # A query within the band reads nodes within the band plus a cell diagonal, and a
        # node's coarse trilinear value averages nodes within a cell diagonal of it, so it is
        # within a cell diagonal of the node's distance (the SDF is 1-Lipschitz).
        diagonal = np.sqrt(3.0) * spacing
        exact = np.abs(values) <= SDF_EXACT_BAND + 2.0 * diagonal
        exact[0::2, 0::2, 0::2] = False  # the coarse nodes are exact already
        index = np.nonzero(exact)
        values[index] = _grid_signed_distance(mesh, lo + spacing * np.stack(index, axis=-1), unreliable)
        return cls(lo, spacing, values.astype(np.float32))

    def query(self, p_OQ: np.ndarray) -> np.ndarray:
        """Trilinear signed distance at points (..., 3) in O, shape (...).

        A point outside the grid gets sqrt(d^2 + s^2) with d its distance to the grid box
        and s the (positive) value at its projection onto the box: a lower bound on its
        true distance, since the box contains the object. The eight corners of every point's
        cell come from one gather of the flattened values.
        """
        p_OQ = np.asarray(p_OQ, dtype=float)
        points = p_OQ.reshape(-1, 3)
        shape = np.array(self.values.shape)
        u = (points - self.p_OGo) / self.spacing
        u_in = np.clip(u, 0.0, shape - 1)
        i0 = np.minimum(np.floor(u_in).astype(np.int64), shape - 2)
        t = u_in - i0
        strides = np.array([shape[1] * shape[2], shape[2], 1])
        corners = self.values.reshape(-1)[(i0 @ strides)[:, None] + _CORNER_OFFSETS @ strides]  # (N, 8)
        w = np.stack([1.0 - t, t], axis=1)  # (N, 2, 3): the weights of the low and high corner per axis
        weights = w[:, _CORNER_OFFSETS[:, 0], 0] * w[:, _CORNER_OFFSETS[:, 1], 1] * w[:, _CORNER_OFFSETS[:, 2], 2]
        value = np.einsum("nc,nc->n", weights, corners)
        outside = np.linalg.norm(u - u_in, axis=1) * self.spacing
        value = np.where(outside > 0.0, np.hypot(outside, np.maximum(value, 0.0)), value)
        return value.reshape(p_OQ.shape[:-1])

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


def _unreliable_normal_faces(mesh: trimesh.Trimesh) -> np.ndarray:
    """Faces (bool per face) that touch a vertex of a degenerate (zero-area) face: near them
    libigl's pseudonormals, and so the sign they give, are undefined."""
    triangles = mesh.triangles
    twice_area = np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1)
    longest = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=2).max(axis=1)
    degenerate = twice_area <= 1e-10 * longest**2
    on_degenerate = np.zeros(len(mesh.vertices), dtype=bool)
    on_degenerate[mesh.faces[degenerate]] = True
    return on_degenerate[mesh.faces].any(axis=1)


def _grid_signed_distance(mesh: trimesh.Trimesh, p_OQ: np.ndarray, unreliable: np.ndarray) -> np.ndarray:
    """Exact signed distances, signed by libigl's pseudonormal test (exact for a closed,
    consistently wound mesh and several times faster than winding numbers); a point whose
    closest face has an unreliable pseudonormal is signed by its winding number instead."""
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    p_OQ = np.ascontiguousarray(p_OQ, dtype=np.float64)
    distance, face, _, _ = igl.signed_distance(p_OQ, vertices, faces, sign_type=igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
    redo = unreliable[np.asarray(face).reshape(-1)]
    if redo.any():
        distance[redo], _, _, _ = igl.signed_distance(
            p_OQ[redo], vertices, faces, sign_type=igl.SIGNED_DISTANCE_TYPE_WINDING_NUMBER
        )
    return distance


def _upsample(values: np.ndarray) -> np.ndarray:
    """Trilinear values at the nodes and the midpoints of a grid: shape n -> 2n - 1 per axis."""
    for axis in range(3):
        v = np.moveaxis(values, axis, 0)
        out = np.empty((2 * v.shape[0] - 1, *v.shape[1:]), dtype=v.dtype)
        out[0::2] = v
        out[1::2] = 0.5 * (v[:-1] + v[1:])
        values = np.moveaxis(out, 0, axis)
    return values
