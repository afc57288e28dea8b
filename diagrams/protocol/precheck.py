"""Protocol v1, phase 1: the one pre-check of a grasp, before anything is simulated.

A grasp q fails as `invalid` when a joint angle is outside its limits (beyond
``ProtocolConfig.joint_limit_tolerance``) and as `penetration` when the hand overlaps the
object by more than ``ProtocolConfig.max_penetration`` at q. Every reader of the bound (the
rollout, the verifier a method is handed, the methods' ranking and the pipeline's ranker)
goes through `PreCheck`, so a modified config changes all of them together.
"""

from __future__ import annotations

import numpy as np

from diagrams.protocol.outcome import INVALID, PENETRATION, GraspOutcome
from diagrams.station.config import ProtocolConfig, StationConfig, load_station_config
from diagrams.station.station import DeepestPenetration, MakeGraspStation, SetGraspInitialState
from hand_models import HandSpec, grasp_to_rigid_transform
from object_models import ObjectAsset


def passes_penetration(depths, protocol: ProtocolConfig) -> np.ndarray:
    """Whether each penetration depth (m) is within the protocol's bound (NaN: joints outside
    their limits, fails)."""
    return np.asarray(depths, dtype=float) <= protocol.max_penetration


class PreCheck:
    """Phase 1 on a simulated station's context: poses the plant at q (never simulates it) and
    reads the deepest hand-object penetration. ``PreCheck.of_object`` builds its own
    geometry-only station (no tactile sensors) for readers that have none."""

    def __init__(self, hand: HandSpec, station, station_context, protocol: ProtocolConfig):
        self.hand, self.protocol = hand, protocol
        self._station, self._context = station, station_context

    @classmethod
    def of_object(cls, hand: HandSpec, asset: ObjectAsset, config: StationConfig | None = None) -> PreCheck:
        config = config if config is not None else load_station_config()
        station = MakeGraspStation(config, hand, asset, tactile=False)
        return cls(hand, station, station.CreateDefaultContext(), config.protocol)

    def violated_joints(self, theta: np.ndarray) -> list[str]:
        return self.hand.check_theta(theta, tol=self.protocol.joint_limit_tolerance)

    def depth(self, q: np.ndarray) -> float:
        """The penetration (m) at q, 0 when hand and object do not overlap; NaN when q's joints
        are outside their limits (not posed)."""
        X_OH, theta = grasp_to_rigid_transform(np.asarray(q, dtype=float))
        if self.violated_joints(theta):
            return float("nan")
        SetGraspInitialState(self._station, self._context, X_OH, theta)
        return DeepestPenetration(self._station, self._context)

    def depths(self, q: np.ndarray) -> np.ndarray:
        """`depth` of each grasp q (B, 29)."""
        return np.array([self.depth(candidate) for candidate in np.atleast_2d(np.asarray(q, dtype=float))])

    def passes(self, q: np.ndarray) -> np.ndarray:
        """Whether each grasp q (B, 29) passes phase 1."""
        return passes_penetration(self.depths(q), self.protocol)

    def invalid(self, q: np.ndarray) -> GraspOutcome | None:
        """An `invalid` failure where q's joints are outside their limits, else None (no model read)."""
        _, theta = grasp_to_rigid_transform(np.asarray(q, dtype=float))
        violated = self.violated_joints(theta)
        return GraspOutcome(False, INVALID, detail=f"joints outside their limits: {', '.join(violated)}") \
            if violated else None

    def check(self, q: np.ndarray) -> tuple[GraspOutcome | None, float]:
        """(an `invalid` or `penetration` failure or None, the penetration depth in m)."""
        failed = self.invalid(q)
        if failed is not None:
            return failed, float("nan")
        depth = self.depth(q)
        if not passes_penetration(depth, self.protocol):
            return GraspOutcome(False, PENETRATION, detail=f"penetration {depth * 1e3:.1f} mm at q"), depth
        return None, depth
