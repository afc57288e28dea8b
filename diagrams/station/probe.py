"""A simulated station posed at grasps, never simulated: the protocol's pre-check penetration."""

from __future__ import annotations

import numpy as np

from diagrams.station.config import StationConfig, load_station_config
from diagrams.station.station import DeepestPenetration, MakeGraspStation, SetGraspInitialState
from hand_models import HandSpec, grasp_to_rigid_transform
from object_models import ObjectAsset


class PenetrationProbe:
    """The deepest hand-object penetration at grasps on one object, from a simulated station
    without tactile sensors that is posed, never simulated (it reads geometry only)."""

    def __init__(self, hand: HandSpec, asset: ObjectAsset, config: StationConfig | None = None):
        self.hand = hand
        self.config = config if config is not None else load_station_config()
        self.station = MakeGraspStation(self.config, hand, asset, tactile=False)
        self._context = self.station.CreateDefaultContext()

    def depths(self, q: np.ndarray) -> np.ndarray:
        """Penetration (m) at each grasp q (B, 29); NaN where q's joints are outside their
        limits (the pre-check's `invalid`, which is not posed)."""
        tolerance = self.config.protocol.joint_limit_tolerance
        depths = []
        for candidate in np.asarray(q, dtype=float):
            X_OH, theta = grasp_to_rigid_transform(candidate)
            if self.hand.check_theta(theta, tol=tolerance):
                depths.append(float("nan"))
                continue
            SetGraspInitialState(self.station, self._context, X_OH, theta)
            depths.append(DeepestPenetration(self.station, self._context))
        return np.array(depths)
