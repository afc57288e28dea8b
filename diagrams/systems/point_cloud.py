"""Object clouds as Drake ``PointCloud`` values with normals, the form a camera would feed."""

from __future__ import annotations

import numpy as np
from pydrake.perception import BaseField, Fields, PointCloud


def make_point_cloud(points_O, normals_O) -> PointCloud:
    """A PointCloud with xyzs and normals from (N, 3) arrays of points and unit outward normals."""
    points_O, normals_O = np.asarray(points_O, dtype=float), np.asarray(normals_O, dtype=float)
    if points_O.ndim != 2 or points_O.shape[1] != 3 or normals_O.shape != points_O.shape:
        raise ValueError(f"point cloud: points {points_O.shape} and normals {normals_O.shape} must both be (N, 3)")
    cloud = PointCloud(len(points_O), Fields(BaseField.kXYZs | BaseField.kNormals))
    cloud.mutable_xyzs()[:] = points_O.T
    cloud.mutable_normals()[:] = normals_O.T
    return cloud


def cloud_arrays(cloud: PointCloud, port: str) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3), normals (N, 3)) of a cloud arriving on ``port``; a cloud without normals
    or without points is a ValueError naming the port."""
    if not cloud.has_xyzs() or not cloud.has_normals():
        raise ValueError(f"{port}: the point cloud must have xyzs and normals")
    if cloud.size() == 0:
        raise ValueError(f"{port}: the point cloud is empty")
    return np.array(cloud.xyzs().T, dtype=float), np.array(cloud.normals().T, dtype=float)
