"""Runs grasps through the station under protocol v1: pre-check, settle, close, hold, judge.

A ``RolloutRunner`` owns one protocol diagram (`diagrams.protocol.diagram.MakeProtocolDiagram`: the
station, the closer, the hold load and the judge) for one object and runs any number of
grasps on it, so a worker process builds one diagram per object, not per grasp. A grasp is
started through the diagram's ports and the plant's initial state only: the hand at theta
and the object at X_WO = X_OH^-1 in the plant, ``hand.preshape`` fixed to theta and
``hold.direction_W`` to the hold's direction.

The protocol diagram runs until the hand has closed (one plant step into the hold); the
hold itself runs on the station alone with the closer's frozen targets and the load as fixed
inputs (`diagrams.protocol.hold.StationHold`: the same plant steps on the same inputs, without
Python per step, and a proved drop ends early), and the judge's rule gives the outcome.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from diagrams.protocol.closer import Phase
from diagrams.protocol.diagram import MakeProtocolDiagram
from diagrams.protocol.hold import StationHold
from diagrams.protocol.outcome import DISTURBANCE_DIRECTIONS_O, SIM_ERROR, SUCCESS, GraspOutcome
from diagrams.protocol.precheck import PreCheck
from diagrams.station.config import StationConfig, load_station_config
from diagrams.station.station import HAND_INSTANCE, OBJECT_INSTANCE, SetGraspInitialState
from hand_models import HandSpec, grasp_to_rigid_transform
from learned.tactile.reading import TactileReading
from object_models import ObjectAsset

_CLOSED = int(Phase.CLOSED)


@dataclasses.dataclass
class TactileSignature:
    """What the closed hand feels: the tactile reading (None for a station without sensors),
    the hand's joint angles (20,) and the net contact wrench on each tactile link, (16, 6)
    rows [tau_LLo_L, f_L] (simulator truth: a training target, never a model input)."""

    reading: TactileReading | None
    joint_angles: np.ndarray
    contact_wrenches: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        """Flat arrays for storage: pressure (T,), n_O (T, 3), joint_angles (20,),
        contact_wrenches (16, 6)."""
        arrays = {"joint_angles": self.joint_angles, "contact_wrenches": self.contact_wrenches}
        if self.reading is not None:
            arrays.update(pressure=self.reading.pressure, n_O=self.reading.n_O)
        return arrays


@dataclasses.dataclass
class TimeSeries:
    """Samples every ``record_period`` until the end of closing: times t (K,), plant state
    x (K, nq + nv), and per sample the pressure (K, T) (if sensors) and wrenches (K, 16, 6)."""

    t: np.ndarray
    x: np.ndarray
    pressure: np.ndarray | None
    contact_wrenches: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        arrays = {"series_t": self.t, "series_x": self.x, "series_contact_wrenches": self.contact_wrenches}
        if self.pressure is not None:
            arrays["series_pressure"] = self.pressure
        return arrays


@dataclasses.dataclass
class RolloutResult:
    """One executed grasp (``q`` None: the method failed before producing it).
    ``penetration`` is the deepest hand-object overlap at q (m); ``closed_at`` the simulated
    time at which closing ended (s); ``disturbance`` maps each hold direction of O to its
    reason when the disturbance test ran (``robust`` then says whether all six succeeded);
    ``signature`` is the settled tactile signature at the end of closing and ``series`` the
    optional time series up to then (arrays, not in the record)."""

    q: np.ndarray | None
    outcome: GraspOutcome
    penetration: float
    closed_at: float = float("nan")
    robust: bool | None = None
    disturbance: dict[str, str] | None = None
    wall_s: float = 0.0
    cpu_s: float = 0.0
    signature: TactileSignature | None = None
    series: TimeSeries | None = None

    def to_record(self) -> dict:
        """A JSON-serialisable record (NaN written as null; ``q`` None for a grasp the method
        never produced)."""
        def number(x):
            return None if x is None or not np.isfinite(x) else float(x)
        return {
            "q": None if self.q is None else [float(v) for v in self.q],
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
    """The state after settle and close (verification mode): joint angles, X_WO, the time
    closing ended and the settled tactile signature; ``precheck_failure`` is the phase-1
    reason when q was not simulated (the other fields are then None)."""

    q: np.ndarray
    penetration: float
    theta: np.ndarray | None
    X_WO: RigidTransform | None
    closed_at: float
    precheck_failure: str | None
    signature: TactileSignature | None = None
    series: TimeSeries | None = None


class RolloutRunner:
    """Settle-close-hold rollouts of grasps on one object.

    With ``verification=True`` the diagram has the closer only (no hold load, no judge), the
    simulation stops once the hand has closed and ``verify`` returns the settled state.
    ``tactile=False`` builds the station without tactile sensors (the closer then detects
    contact by tracking error alone); ``record_period`` (s) records a ``TimeSeries`` of each
    grasp until the end of closing. ``hold`` is the `StationHold` that runs phase 4 (None in
    verification mode).
    """

    def __init__(self, hand: HandSpec, asset: ObjectAsset, config: StationConfig | None = None,
                 meshcat=None, verification: bool = False, tactile: bool = True,
                 record_period: float | None = None):
        self.hand, self.asset = hand, asset
        self.config = config if config is not None else load_station_config()
        self.verification = verification
        self.tactile = tactile
        if record_period is not None and not record_period > 0:
            raise ValueError(f"RolloutRunner: record_period must be positive, got {record_period}")
        self.record_period = record_period
        self.diagram = MakeProtocolDiagram(self.config, hand, asset, meshcat=meshcat, verification=verification,
                                           tactile=tactile)
        self.station = self.diagram.GetSubsystemByName("station")
        self.plant = self.station.GetSubsystemByName("plant")
        self.closer = self.diagram.GetSubsystemByName("closer")
        self.judge = None if verification else self.diagram.GetSubsystemByName("judge")
        self.load = None if verification else self.diagram.GetSubsystemByName("hold_load")
        self.hold = None if verification else StationHold(self.station, asset, self.config.protocol)
        self._hand_instance = self.plant.GetModelInstanceByName(HAND_INSTANCE)
        self._object_body = self.plant.GetBodyByName(OBJECT_INSTANCE)
        self.simulator = Simulator(self.diagram)
        self.simulator.set_monitor(self._monitor)
        # The simulator keeps one context: the closer's, read after every step, is cached.
        self._closer_context = self.closer.GetMyContextFromRoot(self.simulator.get_context())
        self._default_context = self.diagram.CreateDefaultContext()
        self._precheck = PreCheck(hand, self.station, self.station.GetMyMutableContextFromRoot(
            self.simulator.get_mutable_context()), self.config.protocol)
        self._settled = None
        self._samples: list | None = None
        protocol = self.config.protocol
        self._max_time = protocol.settle_duration + protocol.close_max_duration + 2 * protocol.control_period

    @property
    def context(self):
        return self.simulator.get_context()

    @property
    def settled_context(self):
        """The diagram context at the end of the last grasp's closing (None before that)."""
        return self._settled

    def signature(self, root_context) -> TactileSignature:
        """The tactile reading, joint angles and link contact wrenches in a station context."""
        reading = self.diagram.GetOutputPort("hand.tactile").Eval(root_context) if self.tactile else None
        wrenches = self.diagram.GetOutputPort("hand.contact_wrenches").Eval(root_context)
        theta = self.plant.GetPositions(self.plant.GetMyContextFromRoot(root_context), self._hand_instance)
        return TactileSignature(reading, np.array(theta), np.array(wrenches).reshape(len(self.hand.tactile_links), 6))

    def _record(self, root_context) -> None:
        t = root_context.get_time()
        if self._samples is None or (self._samples and t < self._samples[-1][0] + self.record_period - 1e-9):
            return
        signature = self.signature(root_context)
        x = self.plant.GetPositionsAndVelocities(self.plant.GetMyContextFromRoot(root_context))
        pressure = None if signature.reading is None else signature.reading.pressure
        self._samples.append((t, np.array(x), pressure, signature.contact_wrenches))

    def _series(self) -> TimeSeries | None:
        if not self._samples:
            return None
        t, x, pressure, wrenches = zip(*self._samples)
        return TimeSeries(np.array(t), np.stack(x), None if pressure[0] is None else np.stack(pressure),
                          np.stack(wrenches))

    def _monitor(self, root_context):
        if self.closer.phase(self._closer_context) != _CLOSED:
            self._record(root_context)
            return EventStatus.Succeeded()
        return EventStatus.ReachedTermination(self.closer, "the hand has closed")

    def _reset(self, X_OH: RigidTransform, theta: np.ndarray, hold_direction_O) -> None:
        context = self.simulator.get_mutable_context()
        context.SetTimeStateAndParametersFrom(self._default_context)
        SetGraspInitialState(self.station, self.station.GetMyMutableContextFromRoot(context), X_OH, theta)
        self._R_WO0 = X_OH.inverse().rotation().matrix()
        self.diagram.GetInputPort("hand.preshape").FixValue(context, theta)
        if not self.verification:
            self._fix_hold_direction(context, hold_direction_O)
        self._settled = None
        self._samples = [] if self.record_period is not None else None

    def precheck(self, q) -> tuple[GraspOutcome | None, float]:
        """Phase 1 (`PreCheck.check`): an `invalid` or `penetration` failure or None, and the
        penetration depth in m; poses the station at q."""
        return self._precheck.check(q)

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
            self._close()
            closed_at = self.closer.progress(self._closer_context).closed_at
            signature = self.signature(self._settled)
            series = self._series()
            outcome = self._hold_along(DISTURBANCE_DIRECTIONS_O["-z"])
            robust, by_direction = self._disturbance_test(outcome) if disturbance else (None, None)
        except (RuntimeError, ValueError) as error:
            outcome = GraspOutcome(False, SIM_ERROR, detail=str(error))
            closed_at, robust, by_direction, signature, series = float("nan"), None, None, None, None
        return RolloutResult(q, outcome, penetration, closed_at, robust, by_direction,
                             wall_s=time.perf_counter() - wall0, cpu_s=time.process_time() - cpu0,
                             signature=signature, series=series)

    def verify(self, q, precheck: bool = True) -> SettledGrasp:
        """Phases 1-3 only, as a method may run them at inference: the settled state, no outcome.
        ``precheck=False`` skips phase 1's penetration test, which reads the object model: the
        hand closes wherever it is told, as a real hand (and the diagram's verification) does,
        and ``penetration`` is NaN; joints outside their limits are still refused."""
        if not self.verification:
            raise RuntimeError("RolloutRunner.verify: build the runner with verification=True")
        q = np.asarray(q, dtype=float)
        failed, penetration = self.precheck(q) if precheck else (self._precheck.invalid(q), float("nan"))
        if failed is not None:
            return SettledGrasp(q, penetration, None, None, float("nan"), failed.reason)
        X_OH, theta = grasp_to_rigid_transform(q)
        self._reset(X_OH, theta, DISTURBANCE_DIRECTIONS_O["-z"])
        self._close()
        plant_context = self.plant.GetMyContextFromRoot(self.context)
        return SettledGrasp(q, penetration, self.plant.GetPositions(plant_context, self._hand_instance),
                            self.plant.GetFreeBodyPose(plant_context, self._object_body),
                            self.closer.progress(self._closer_context).closed_at, None,
                            self.signature(self.context), self._series())

    def _fix_hold_direction(self, context, hold_direction_O) -> None:
        self.diagram.GetInputPort("hold.direction_W").FixValue(context, self._R_WO0 @ np.asarray(hold_direction_O))

    def _close(self) -> None:
        """Phases 2-3 from a reset: simulates until the hand has closed (the monitor stops one
        plant step later, which with the hold load is the hold's first step) and keeps that
        context as ``settled_context``."""
        self.simulator.Initialize()
        self.simulator.AdvanceTo(self._max_time)
        if self.closer.phase(self._closer_context) != _CLOSED:
            raise RuntimeError("the protocol did not finish within its time")
        self._settled = self.context.Clone()

    def _hold_along(self, hold_direction_O) -> GraspOutcome:
        """Phases 4-5 from the settled context with the load along ``hold_direction_O`` (O at
        the start of the grasp), on the station alone (`StationHold`)."""
        settled = self._settled
        closer_context = self.closer.GetMyContextFromRoot(settled)
        progress = self.closer.progress(closer_context)
        state = self.plant.GetPositionsAndVelocities(self.plant.GetMyContextFromRoot(settled))
        if not np.all(np.isfinite(state)):
            return GraspOutcome(False, SIM_ERROR, detail="the simulation diverged (non-finite state)")
        result = self.hold.hold(
            self.station.GetMyContextFromRoot(settled),
            self.closer.GetOutputPort("hand.desired_state").Eval(closer_context),
            self._R_WO0 @ np.asarray(hold_direction_O), self.load.weight,
            self.judge.hold_start(self.judge.GetMyContextFromRoot(settled)),
            progress.start + progress.closed_at + self.config.protocol.hold_duration)
        return result.outcome

    def _disturbance_test(self, main: GraspOutcome):
        """Repeats the hold from the settled state along the other five directions of O (all
        of them, so each direction's reason is recorded), once the main hold succeeded."""
        by_direction = {"-z": main.reason}
        if not main.success:
            return False, by_direction
        for name, d_O in DISTURBANCE_DIRECTIONS_O.items():
            if name != "-z":
                by_direction[name] = self._hold_along(d_O).reason
        return all(reason == SUCCESS for reason in by_direction.values()), by_direction
