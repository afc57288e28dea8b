"""The checks every object point cloud passes before a model or a method sees it, the check of
a camera viewpoint, and the downsampling of a cloud too large for the models (`downsample_index`)."""

from __future__ import annotations

import numpy as np

MIN_POINTS = 16
LINE_RMS = 1e-4  # m: a cloud thinner than this along its second principal axis is a line
# A larger cloud is downsampled to this many points: palm-diffusion's time and memory grow with
# N (2,048 points: 1.5 s to propose 64 candidates here; 8,192: 8 s; 1,000,000: 108 s and 4 GB for
# `grasp --cloud`), and the models saw clouds of 1,024 (library and camera clouds).
MAX_POINTS = 2048
THIN = 4  # farthest-point sampling runs on a seeded random subset of THIN * num points of a larger cloud


def check_cloud(points, normals=None, name: str = "cloud", min_points: int = MIN_POINTS):
    """(points, normals) as float arrays (N, 3), after checking them; a ValueError names
    ``name`` and the problem: another shape, fewer than ``min_points`` points, NaN or
    infinite values, normals that do not match the points or have (near) zero length, and
    all points on a line (RMS spread below 0.1 mm along the second principal axis). A flat
    cloud (a box seen face-on) carries geometry and passes: the methods plan from it."""
    points = _array(points, f"{name}: points")
    if len(points) < min_points:
        raise ValueError(f"{name}: {len(points)} points, fewer than the {min_points} a grasp needs")
    if normals is not None:
        normals = _array(normals, f"{name}: normals")
        if normals.shape != points.shape:
            raise ValueError(f"{name}: {len(points)} points but {len(normals)} normals")
        short = int(np.sum(np.linalg.norm(normals, axis=1) < 1e-6))
        if short:
            raise ValueError(f"{name}: {short} of {len(normals)} normals have zero length (estimate them first)")
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False) / np.sqrt(len(points))
    if spread[1] < LINE_RMS:
        raise ValueError(f"{name}: all points lie on a line (spread {spread * 1e3} mm along the principal axes)")
    return points, normals


def check_viewpoint(viewpoint, name: str = "cloud") -> np.ndarray:
    """The viewpoint (a camera's position) as a float array (3,); a ValueError names ``name``
    unless it is three finite numbers."""
    array = np.asarray(viewpoint, dtype=float)
    if array.size != 3:
        raise ValueError(f"{name}: viewpoint must be 3 numbers (x, y, z), got shape {array.shape}")
    array = array.reshape(3)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: viewpoint {array.tolist()} is not finite")
    return array


def thin_index(count: int, num: int, rng: np.random.Generator) -> np.ndarray:
    """Indices (sorted) of a random ``THIN * num`` of ``count`` points (all of them when fewer)."""
    if count <= THIN * num:
        return np.arange(count)
    return np.sort(rng.choice(count, THIN * num, replace=False))


def farthest_point_index(points: np.ndarray, num: int) -> np.ndarray:
    """Indices (num,) of ``num`` farthest-point samples of ``points`` (N, 3), the first point first
    (deterministic: the same points give the same indices)."""
    x, y, z = (np.ascontiguousarray(points[:, axis], dtype=float) for axis in range(3))
    if num >= len(x):
        return np.arange(len(x))
    index = np.empty(num, dtype=np.int64)
    distance = np.full(len(x), np.inf)
    current = 0
    for k in range(num):
        index[k] = current
        np.minimum(distance, (x - x[current]) ** 2 + (y - y[current]) ** 2 + (z - z[current]) ** 2, out=distance)
        current = int(distance.argmax())
    return index


def downsample_index(points: np.ndarray, num: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``num`` of ``points`` (N, 3) (all of them when N <= num): farthest-point
    sampling of a random ``THIN * num`` of them (`thin_index`), so deterministic for a given
    ``rng`` seed and in time linear in N."""
    if len(points) <= num:
        return np.arange(len(points))
    subset = thin_index(len(points), num, rng)
    return subset[farthest_point_index(points[subset], num)]


def downsampling_note(count: int, num: int, seed: int) -> str:
    """How `downsample_index` chose ``num`` of ``count`` points, in words."""
    subset = f"a random {THIN * num} of them" if count > THIN * num else "them"
    return f"{count} points downsampled to {num} (farthest-point sampling of {subset}, seed {seed})"


def _array(values, what: str) -> np.ndarray:
    array = np.asarray(values.detach().cpu() if hasattr(values, "detach") else values, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) == 0:
        raise ValueError(f"{what} must have shape (N, 3) with N > 0, got {array.shape}")
    bad = int(np.sum(~np.isfinite(array)))
    if bad:
        raise ValueError(f"{what} hold {bad} NaN or infinite values")
    return array
