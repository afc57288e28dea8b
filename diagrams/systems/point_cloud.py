"""Object clouds as Drake ``PointCloud`` values with normals, the form a camera would feed, and
the optional input of the cameras' depth views beside them."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.perception import BaseField, Fields, PointCloud

from learned.points.free_space import DepthView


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


def declare_views_input(system) -> None:
    """Declares a system's optional ``object.views`` input: the depth views in O of the cameras
    that gave ``object.cloud`` (a tuple of `learned.points.free_space.DepthView`), so that the
    hand is kept out of the space they never saw; unconnected where none are known."""
    system.DeclareAbstractInputPort("object.views", AbstractValue.Make(()))


def views_input(system, context) -> tuple[DepthView, ...]:
    """The views on ``system``'s ``object.views`` input (`declare_views_input`), () unconnected;
    anything but DepthViews there is a ValueError naming the port."""
    port = system.GetInputPort("object.views")
    views = tuple(port.Eval(context)) if port.HasValue(context) else ()
    if not all(isinstance(view, DepthView) for view in views):
        raise ValueError(f"{system.get_name() or type(system).__name__} object.views: expected DepthViews, got "
                         f"{sorted({type(view).__name__ for view in views})}")
    return views
