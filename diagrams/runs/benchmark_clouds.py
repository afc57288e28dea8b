"""The clouds a benchmark plans from: an object's whole surface cloud, and what the camera of
``diagrams/station/camera_station.yaml`` sees of it from two fixed, seeded directions of a
camera above a table (`diagrams.station.cameras.tabletop_directions`, the upper hemisphere of
O, seeded per object), 0.5 m away: one view (the first direction) and two fused views, each
cropped, normals estimated, 1024 points kept (`diagrams.station.cameras.capture_views`), with
its cameras' depth views."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform

from diagrams.runs.cloud_grasps import in_cloud_frame
from diagrams.runs.objects import object_rng
from diagrams.station.cameras import (
    CAMERA_STATION,
    VIEW_CROP_RADIUS,
    VIEW_DISTANCE,
    PartialCloud,
    capture_views,
    tabletop_directions,
)
from diagrams.station.config import load_station_config
from diagrams.station.station import MakeGraspStation
from hand_models import HandSpec
from learned.points.free_space import DepthView
from learned.threads import torch_threads
from object_models import ObjectAsset

VIEWS = {"full": 0, "one view": 1, "two views": 2}  # each cloud's number of camera views
CLOUDS = tuple(VIEWS)


@dataclasses.dataclass(frozen=True)
class BenchmarkCloud:
    """One cloud of an object in O: points and normals (N, 3), its cameras' depth views (none
    for the whole surface), the directions they looked from (V, 3) and the seconds the camera
    took per view (render, cloud, normals, depth view)."""

    points_O: np.ndarray
    normals_O: np.ndarray
    views: tuple[DepthView, ...]
    directions_O: np.ndarray
    seconds_per_view: float

    def planning_frame(self) -> tuple[np.ndarray, np.ndarray, tuple[DepthView, ...]]:
        """(p_OK, the points in K, the views in K), K the frame the deployable path plans in: the
        cloud frame (`in_cloud_frame`) of a camera's cloud, O itself for the whole surface (as
        ``palmgrasp eval`` gives it). K shares O's axes, so the normals are the same in both."""
        if not self.views:
            return np.zeros(3), self.points_O, ()
        return in_cloud_frame(self.points_O, self.views)


class BenchmarkCamera:
    """The camera of `benchmark_clouds` for ``asset``, its directions seeded by ``seed`` and the
    object's id (`object_rng`), so every benchmark and resume sees the same views."""

    def __init__(self, asset: ObjectAsset, hand: HandSpec, seed: int):
        self.directions_O = tabletop_directions(object_rng(seed, asset.id), max(VIEWS.values()))
        self._config = load_station_config(CAMERA_STATION)
        self._station = MakeGraspStation(self._config, hand, asset, tactile=False)
        self._context = self._station.CreateDefaultContext()

    def see(self, count: int, X_OM: RigidTransform | None = None) -> PartialCloud:
        """The cloud of the first ``count`` views, in O; with ``X_OM``, of the object moved
        there since (`capture_views`, whose ValueError a view that sees too little is)."""
        with torch_threads(1):
            return capture_views(self._station, self._context, self._config.cameras, self.directions_O[:count],
                                 VIEW_DISTANCE, VIEW_CROP_RADIUS, X_OM=X_OM)


def benchmark_clouds(asset: ObjectAsset, hand: HandSpec, seed: int, clouds=CLOUDS) -> dict[str, BenchmarkCloud]:
    """``asset``'s clouds named in ``clouds`` (of `CLOUDS`), seen by its `BenchmarkCamera`; a
    view that sees too little of the object is `capture_views`' ValueError."""
    unknown = sorted(set(clouds) - set(CLOUDS))
    if unknown:
        raise ValueError(f"clouds {unknown}: expected some of {list(CLOUDS)}")
    out = {}
    if "full" in clouds:
        out["full"] = BenchmarkCloud(asset.points_O, asset.normals_O, (), np.zeros((0, 3)), 0.0)
    if any(VIEWS[name] for name in clouds):
        camera = BenchmarkCamera(asset, hand, seed)
        for name in clouds:
            count = VIEWS[name]
            if count:
                seen = camera.see(count)
                out[name] = BenchmarkCloud(seen.points_O, seen.normals_O, seen.views, camera.directions_O[:count],
                                           seen.seconds / count)
    return out
