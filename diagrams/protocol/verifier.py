"""The only simulation a grasp method may run at inference: protocol phases 1-3.

`GraspVerifier` is handed to a method inside its `GraspRequest`. It runs the pre-check
(phase 1) and settle-close in the station's verification mode (phases 1-3: closer only, no
hold load, no judge, so there is no outcome to read), and returns only what a real hand
reports (joint angles, taxel pressures) plus the pre-check's penetration. It counts what it
ran, and the runner writes the counts into every record of the object.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from diagrams.protocol.precheck import PreCheck, passes_penetration
from diagrams.protocol.rollout import RolloutRunner
from diagrams.station.config import StationConfig
from hand_models import HandSpec
from object_models import ObjectAsset


@dataclasses.dataclass(frozen=True)
class VerifiedGrasp:
    """A grasp after settle-close: ``theta`` the settled joint angles (20) and ``pressure``
    the settled taxel pressures (T,) in N/cm^2 (None without sensors), ``closed_at`` the
    simulated time closing ended (s); ``precheck_failure`` the phase-1 reason (`invalid`,
    `penetration`) when q was not simulated, the other fields then None or NaN."""

    q: np.ndarray
    penetration: float
    precheck_failure: str | None
    theta: np.ndarray | None
    pressure: np.ndarray | None
    closed_at: float


class GraspVerifier:
    """Phases 1-3 on one object (the object model stays inside; a method sees none of it).

    ``penetration(q)``: the pre-check penetration (m) at each grasp q (B, 29), NaN where the
    joints are outside their limits. ``settle_close(q)``: one grasp through phases 1-3; with
    ``precheck=False`` phase 1 refuses only joints outside their limits and never reads the
    object model (the hand closes wherever it is told, as the deployable path's hand does).
    ``counts``: how many grasps each has been asked for, how many of the pre-checked ones
    passed (``precheck_passed``: within the protocol's penetration bound and joint limits), how
    many settle-closes ran phase 1 on the model (``settle_close_precheck``), and
    ``cpu_s``, the core-seconds both spent (this process's CPU time, models built on first use).
    ``on_settle_close(1)`` is called after each settle-close (a run's progress report).
    """

    def __init__(self, hand: HandSpec, asset: ObjectAsset, config: StationConfig,
                 on_settle_close: Callable[[int], None] | None = None):
        self.__hand, self.__asset, self.__config = hand, asset, config
        self.__on_settle_close = on_settle_close
        self.__precheck: PreCheck | None = None
        self.__runner: RolloutRunner | None = None
        self.__counts = {"precheck": 0, "precheck_passed": 0, "settle_close": 0, "settle_close_precheck": 0,
                         "cpu_s": 0.0}

    @property
    def counts(self) -> dict[str, int | float]:
        return dict(self.__counts)

    def penetration(self, q: np.ndarray) -> np.ndarray:
        cpu0 = time.process_time()
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if self.__precheck is None:
            self.__precheck = PreCheck.of_object(self.__hand, self.__asset, self.__config)
        depths = self.__precheck.depths(q)
        self.__counts["precheck"] += len(q)
        self.__counts["precheck_passed"] += int(np.sum(self.passes(depths)))
        self.__counts["cpu_s"] += time.process_time() - cpu0
        return depths

    def passes(self, depths: np.ndarray) -> np.ndarray:
        """Whether each pre-check penetration (from ``penetration``) is within the protocol's bound."""
        return passes_penetration(depths, self.__config.protocol)

    def settle_close(self, q: np.ndarray, precheck: bool = True) -> VerifiedGrasp:
        cpu0 = time.process_time()
        if self.__runner is None:
            self.__runner = RolloutRunner(self.__hand, self.__asset, self.__config, verification=True)
        self.__counts["settle_close"] += 1
        self.__counts["settle_close_precheck"] += int(precheck)
        settled = self.__runner.verify(q, precheck)
        self.__counts["cpu_s"] += time.process_time() - cpu0
        if self.__on_settle_close is not None:
            self.__on_settle_close(1)
        reading = None if settled.signature is None else settled.signature.reading
        return VerifiedGrasp(settled.q, settled.penetration, settled.precheck_failure, settled.theta,
                             None if reading is None else np.array(reading.pressure), settled.closed_at)
