"""The geometry-only probe a method may run: the protocol's pre-check penetration (phase 1)."""

from __future__ import annotations

import numpy as np

from diagrams.methods.interface import GraspRequest
from diagrams.station.probe import PenetrationProbe


def penetration_depths(request: GraspRequest, q: np.ndarray) -> np.ndarray:
    """The protocol's pre-check penetration (m) at each grasp q (B, 29) on the request's object."""
    return PenetrationProbe(request.hand, request.asset).depths(q)
