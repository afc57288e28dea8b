"""The geometry-only probe a method may run: the protocol's pre-check penetration (phase 1)."""

from __future__ import annotations

import numpy as np

from diagrams.methods.interface import GraspRequest


def penetration_depths(request: GraspRequest, q: np.ndarray) -> np.ndarray:
    """The protocol's pre-check penetration (m) at each grasp q (B, 29) on the request's object,
    from a station without tactile sensors (phase 1, which a method may run)."""
    from diagrams.runs.rollout import RolloutRunner
    probe = RolloutRunner(request.hand, request.asset, verification=True, tactile=False)  # geometry only
    return np.array([probe.precheck(candidate)[1] for candidate in q])
