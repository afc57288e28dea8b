"""The checks every object point cloud passes before a model or a method sees it."""

from __future__ import annotations

import numpy as np

MIN_POINTS = 16
FLAT_RMS = 1e-4  # m: a cloud thinner than this along a principal axis is a line or a plane


def check_cloud(points, normals=None, name: str = "cloud", min_points: int = MIN_POINTS):
    """(points, normals) as float arrays (N, 3), after checking them; a ValueError names
    ``name`` and the problem: another shape, fewer than ``min_points`` points, NaN or
    infinite values, normals that do not match the points or have (near) zero length, and
    all points on a line or on a plane (RMS spread below 0.1 mm along a principal axis)."""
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
    if spread[1] < FLAT_RMS:
        raise ValueError(f"{name}: all points lie on a line (spread {spread * 1e3} mm along the principal axes)")
    if spread[2] < FLAT_RMS:
        raise ValueError(f"{name}: all points lie on a plane (spread {spread * 1e3} mm along the principal axes)")
    return points, normals


def _array(values, what: str) -> np.ndarray:
    array = np.asarray(values.detach().cpu() if hasattr(values, "detach") else values, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) == 0:
        raise ValueError(f"{what} must have shape (N, 3) with N > 0, got {array.shape}")
    bad = int(np.sum(~np.isfinite(array)))
    if bad:
        raise ValueError(f"{what} hold {bad} NaN or infinite values")
    return array
