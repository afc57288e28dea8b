"""Runs grasps through the station under protocol v1: pre-check, settle, close, hold, judge.

A ``RolloutRunner`` owns one station for one object and runs any number of grasps on it by
resetting its context, so a worker process builds one diagram per object, not per grasp.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from diagrams.config import StationConfig, load_station_config
from diagrams.outcome import INVALID, PENETRATION, SIM_ERROR, SUCCESS, GraspOutcome
from diagrams.settle_close_hold import Phase
from diagrams.station import OBJECT_INSTANCE, MakeGraspStation
from hand_models import HandSpec, grasp_to_rigid_transform
from object_models import ObjectAsset

# The disturbance test: hold directions in the object frame O (protocol v1).
DISTURBANCE_DIRECTIONS_O = {
    "-z": (0.0, 0.0, -1.0), "+z": (0.0, 0.0, 1.0), "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
}


@dataclasses.dataclass
class RolloutResult:
    """One executed grasp. ``penetration`` is the deepest hand-object overlap at q (m);
    ``closed_at`` the simulated time at which closing ended (s); ``disturbance`` maps each
    hold direction of O to its reason when the disturbance test ran (``robust`` then says
    whether all six succeeded)."""

    q: np.ndarray
    outcome: GraspOutcome
    penetration: float
    closed_at: float = float("nan")
    robust: bool | None = None
    disturbance: dict[str, str] | None = None
    wall_s: float = 0.0
    cpu_s: float = 0.0

    def to_record(self) -> dict:
        """A JSON-serialisable record (NaN written as null)."""
        def number(x):
            return None if x is None or not np.isfinite(x) else float(x)
        return {
            "q": [float(v) for v in self.q],
            "success": self.outcome.success,
            "reason": self.outcome.reason,
            "detail": self.outcome.detail,
            "displacement": number(self.outcome.displacement),
            "penetration": number(self.penetration),
            "closed_at": number(self.closed_at),
            "robust": self.robust,
            "disturbance": self.disturbance,
            "wall_s": self.wall_s,
            "cpu_s": self.cpu_s,
        }


@dataclasses.dataclass
class SettledGrasp:
    """The state after settle and close (verification mode): joint angles, X_WO, and the
    time closing ended; ``precheck_failure`` is the phase-1 reason when q was not simulated."""

    q: np.ndarray
    penetration: float
    theta: np.ndarray | None
    X_WO: RigidTransform | None
    closed_at: float
    precheck_failure: str | None


class RolloutRunner:
    """Settle-close-hold rollouts of grasps on one object.

    With ``verification=True`` the station stops after closing and ``run`` returns the
    settled plant state instead of an outcome (see ``verify``).
    """

    def __init__(self, hand: HandSpec, asset: ObjectAsset, config: StationConfig | None = None,
                 meshcat=None, verification: bool = False):
        self.hand, self.asset = hand, asset
        self.config = config if config is not None else load_station_config()
        self.verification = verification
        self.diagram = MakeGraspStation(self.config, hand, asset, meshcat=meshcat, verification=verification)
        self.plant = self.diagram.GetSubsystemByName("plant")
        self.controller = self.diagram.GetSubsystemByName("controller")
        self._hand_instance = self.plant.GetModelInstanceByName("hand")
        self._object_body = self.plant.GetBodyByName(OBJECT_INSTANCE)
        self.simulator = Simulator(self.diagram)
        self.simulator.set_monitor(self._monitor)
        self._default_context = self.diagram.CreateDefaultContext()
        self._settled = None
        protocol = self.config.protocol
        self._max_time = (protocol.settle_duration + protocol.close_max_duration
                          + protocol.hold_duration + 2 * protocol.control_period)

    @property
    def context(self):
        return self.simulator.get_context()

    @property
    def settled_context(self):
        """The diagram context at the end of the last grasp's closing (None before that)."""
        return self._settled

    def _monitor(self, root_context):
        progress = self.controller.progress(self.controller.GetMyContextFromRoot(root_context))
        if progress.phase == Phase.HOLD and self._settled is None:
            self._settled = root_context.Clone()
        if progress.phase == Phase.DONE:
            return EventStatus.ReachedTermination(self.controller, "protocol finished")
        return EventStatus.Succeeded()

    def _reset(self, X_OH: RigidTransform, theta: np.ndarray, hold_direction_O) -> None:
        context = self.simulator.get_mutable_context()
        context.SetTimeStateAndParametersFrom(self._default_context)
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        X_WO = X_OH.inverse()
        self.plant.SetPositions(plant_context, self._hand_instance, theta)
        self.plant.SetFreeBodyPose(plant_context, self._object_body, X_WO)
        self._R_WO0 = X_WO.rotation().matrix()
        self.controller.set_progress(
            self.controller.GetMyMutableContextFromRoot(context),
            self.controller.initial_progress(theta, self._R_WO0 @ np.asarray(hold_direction_O)))
        self._settled = None

    def _penetration(self, X_OH: RigidTransform, theta: np.ndarray) -> float:
        """Deepest hand-object penetration (m) at the pose, 0 when they do not overlap."""
        self._reset(X_OH, theta, DISTURBANCE_DIRECTIONS_O["-z"])
        query = self.diagram.GetOutputPort("query_object").Eval(self.simulator.get_context())
        return max((pair.depth for pair in query.ComputePointPairPenetration()), default=0.0)

    def precheck(self, q) -> tuple[GraspOutcome | None, float]:
        """Phase 1: (an `invalid` or `penetration` failure or None, the penetration depth in m)."""
        X_OH, theta = grasp_to_rigid_transform(q)
        violated = self.hand.check_theta(theta, tol=self.config.protocol.joint_limit_tolerance)
        if violated:
            return GraspOutcome(False, INVALID, detail=f"joints outside their limits: {', '.join(violated)}"), float("nan")
        depth = self._penetration(X_OH, theta)
        if depth > self.config.protocol.max_penetration:
            return GraspOutcome(False, PENETRATION, detail=f"penetration {depth * 1e3:.1f} mm at q"), depth
        return None, depth

    def run(self, q, disturbance: bool = False) -> RolloutResult:
        """Executes grasp q. A simulation that raises or diverges is a `sim_error` result."""
        if self.verification:
            raise RuntimeError("RolloutRunner.run: this runner is in verification mode; use verify()")
        wall0, cpu0 = time.perf_counter(), time.process_time()
        q = np.asarray(q, dtype=float)
        X_OH, theta = grasp_to_rigid_transform(q)
        failed, penetration = self.precheck(q)
        if failed is not None:
            return RolloutResult(q, failed, penetration, wall_s=time.perf_counter() - wall0,
                                 cpu_s=time.process_time() - cpu0)
        try:
            self._reset(X_OH, theta, DISTURBANCE_DIRECTIONS_O["-z"])
            outcome = self._simulate()
            closed_at = self.controller.progress(self._controller_context()).closed_at
            robust, by_direction = None, None
            if disturbance:
                robust, by_direction = self._disturbance_test(outcome)
        except (RuntimeError, ValueError) as error:
            outcome, closed_at, robust, by_direction = GraspOutcome(False, SIM_ERROR, detail=str(error)), float("nan"), None, None
        return RolloutResult(q, outcome, penetration, closed_at, robust, by_direction,
                             wall_s=time.perf_counter() - wall0, cpu_s=time.process_time() - cpu0)

    def verify(self, q) -> SettledGrasp:
        """Phases 1-3 only, as a method may run them at inference: the settled state, no outcome."""
        if not self.verification:
            raise RuntimeError("RolloutRunner.verify: build the runner with verification=True")
        q = np.asarray(q, dtype=float)
        failed, penetration = self.precheck(q)
        if failed is not None:
            return SettledGrasp(q, penetration, None, None, float("nan"), failed.reason)
        X_OH, theta = grasp_to_rigid_transform(q)
        self._reset(X_OH, theta, DISTURBANCE_DIRECTIONS_O["-z"])
        self.simulator.Initialize()
        self.simulator.AdvanceTo(self._max_time)
        plant_context = self.plant.GetMyContextFromRoot(self.context)
        return SettledGrasp(q, penetration, self.plant.GetPositions(plant_context, self._hand_instance),
                            self.plant.GetFreeBodyPose(plant_context, self._object_body),
                            self.controller.progress(self._controller_context()).closed_at, None)

    def _controller_context(self):
        return self.controller.GetMyContextFromRoot(self.simulator.get_context())

    def _simulate(self) -> GraspOutcome:
        self.simulator.Initialize()
        self.simulator.AdvanceTo(self._max_time)
        state = self.plant.GetPositionsAndVelocities(self.plant.GetMyContextFromRoot(self.context))
        if not np.all(np.isfinite(state)):
            return GraspOutcome(False, SIM_ERROR, detail="the simulation diverged (non-finite state)")
        outcome = self.controller.progress(self._controller_context()).outcome
        if outcome is None:
            return GraspOutcome(False, SIM_ERROR, detail="the protocol did not finish within its time")
        return outcome

    def _disturbance_test(self, main: GraspOutcome):
        """Repeats the hold from the settled state along the other five directions of O (all
        of them, so each direction's reason is recorded), once the main hold succeeded."""
        by_direction = {"-z": main.reason}
        if not main.success:
            return False, by_direction
        settled = self._settled
        for name, d_O in DISTURBANCE_DIRECTIONS_O.items():
            if name == "-z":
                continue
            context = self.simulator.get_mutable_context()
            context.SetTimeStateAndParametersFrom(settled)
            controller_context = self.controller.GetMyMutableContextFromRoot(context)
            progress = self.controller.progress(controller_context)
            self.controller.set_progress(controller_context, dataclasses.replace(
                progress, hold_direction_W=self._R_WO0 @ np.asarray(d_O)))
            self._settled = settled
            by_direction[name] = self._simulate().reason
        return all(reason == SUCCESS for reason in by_direction.values()), by_direction
