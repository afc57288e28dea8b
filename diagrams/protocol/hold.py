"""Protocol phase 4 on the station alone: the hold from a settled state, without the
protocol's Python systems, ended as soon as its outcome can no longer change.

Once the hand has closed, the closer's targets are frozen and the hold load is constant, so
the station (plant and scene graph, none of the protocol's Python systems) is simulated with
those inputs fixed, from the settled protocol context: the same plant steps on the same inputs
as in the protocol diagram, so the same states. The judge's rule (`hold_verdict`) decides at
the end.

What a drop reports (`GraspOutcome.lost_at`, ``displacement_at_loss``): when the hand last
touched the object, to the plant step, and the object's displacement then. At each check the
hold notes whether the hand touches the object (the plant's contact results) and keeps a copy
of the state where it does; only once the outcome is a drop does it replay, one step at a
time, from the last state seen touching (or from the start) to where the hold ended, noting
every state in contact. The replay repeats the same steps from the same state, and the outcome
and its displacement come from the first pass whatever it finds: reading the state never
changes a step, so both are bit-identical to a hold that does not look.

Early end (a drop, proved): the object's ball B(p_WO, r_O) (r_O bounds its collision pieces
about the centre of mass) is apart from the hand's ball B(c_W, R_H) (R_H bounds every hand
collision geometry in every joint configuration: the lengths along each kinematic chain plus
the geometry's extent), and with s = p_WO - c_W, r = p_WO - p_WO_start, v the object's velocity
and a = F/m the load's acceleration: s.v, s.a, r.v, r.a and v.a are all >= 0 and |r| is
beyond the success bound. Under the plant's step (v' = v + h a, p' = p + h v' while nothing
touches) those stay >= 0, so |s| and |r| never shrink: no contact ever again, and the
displacement only grows. The final position follows in closed form after n more steps,
p_n = p + n h v + h^2 a n (n + 1) / 2, and the outcome is `dropped`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Sphere
from pydrake.multibody.tree import JointIndex, RevoluteJoint, WeldJoint
from pydrake.systems.analysis import InitializeParams, Simulator

from diagrams.protocol.hold_load import hold_force
from diagrams.protocol.judge import hold_verdict, object_in_contact
from diagrams.protocol.outcome import DROPPED, GraspOutcome, dropped
from diagrams.station.config import ProtocolConfig
from diagrams.station.station import HAND_INSTANCE, OBJECT_INSTANCE
from object_models import ObjectAsset

CHECK_EVERY = 25  # plant steps between checks for a proved drop


@dataclasses.dataclass(frozen=True)
class HoldResult:
    """The hold's outcome and how it ended: ``extrapolated_steps`` plant steps were not
    simulated because the drop was already proved (0: simulated to the end)."""

    outcome: GraspOutcome
    extrapolated_steps: int


class StationHold:
    """Runs holds of one object on ``station`` (a simulated `MakeGraspStation`).

    ``hold(station_context, desired_state, direction_W, weight, p_WO_start, t_end)`` copies
    the settled station context, fixes ``hand.desired_state`` and the load, and simulates to
    ``t_end`` (or proves a drop first, unless ``prove_drops`` is False); see the module doc.
    """

    def __init__(self, station, asset: ObjectAsset, protocol: ProtocolConfig, prove_drops: bool = True):
        self._station, self._protocol = station, protocol
        self.prove_drops = prove_drops
        self._plant = station.GetSubsystemByName("plant")
        self._object_body = self._plant.GetBodyByName(OBJECT_INSTANCE)
        self._mass = self._object_body.default_mass()
        self._simulator = Simulator(station)
        self._context = self._simulator.get_mutable_context()
        self._plant_context = station.GetMutableSubsystemContext(self._plant, self._context)
        self._time_step = self._plant.time_step()
        self._c_W, self._R_hand = hand_ball_W(self._plant, station.GetSubsystemByName("scene_graph"),
                                              self._plant.CreateDefaultContext())
        self._contacts = station.GetOutputPort("contact_results")
        # Copies of the hold's context: at its start and at the last check that saw contact.
        self._start, self._touched = station.CreateDefaultContext(), station.CreateDefaultContext()
        self._r_object = max(float(np.linalg.norm(trimesh.load(str(p), force="mesh").vertices, axis=1).max())
                             for p in asset.convex_piece_paths)

    def hold(self, station_context, desired_state, direction_W, weight: float, p_WO_start,
             t_end: float) -> HoldResult:
        self._context.SetTimeStateAndParametersFrom(station_context)
        self._station.GetInputPort("hand.desired_state").FixValue(self._context, desired_state)
        self._station.GetInputPort("object.applied_force").FixValue(
            self._context, hold_force(self._object_body.index(), weight, direction_W))
        self._simulator.Initialize()
        a = float(weight) / self._mass * np.asarray(direction_W, dtype=float)
        h, t0 = self._time_step, self._context.get_time()
        # The judge reads the state at its update at t_end, before the plant steps there: the
        # result of the steps at t0, t0 + h, ..., t_end - h. Targets half a step past the last
        # step wanted keep the count exact whatever the rounding of the times.
        steps = round((t_end - t0) / h)
        self._start.SetTimeStateAndParametersFrom(self._context)
        touched = 0 if self._touching() else None  # steps done at the last check that saw contact
        if touched is not None:
            self._touched.SetTimeStateAndParametersFrom(self._context)
        done = 0
        while done < steps:
            done = min(steps, done + CHECK_EVERY)
            self._simulator.AdvanceTo(t0 + (done - 0.5) * h)
            if not np.all(np.isfinite(self._plant.GetPositionsAndVelocities(self._plant_context))):
                raise RuntimeError("the simulation diverged (non-finite state)")
            p, v = self._object_state()
            remaining = steps - done
            if remaining > 0 and self.prove_drops and self._drop_proved(p, v, a, np.asarray(p_WO_start)):
                p_end = p + remaining * h * v + h * h * a * remaining * (remaining + 1) / 2
                displacement = float(np.linalg.norm(p_end - p_WO_start))
                loss = self._loss(touched, done, p_WO_start, t_end)
                return HoldResult(dropped(displacement, *loss, self._protocol.hold_duration), remaining)
            if self._touching():
                touched = done
                self._touched.SetTimeStateAndParametersFrom(self._context)
        p, _ = self._object_state()
        outcome = hold_verdict(p, p_WO_start, self._protocol, self._touching)
        if outcome.reason == DROPPED:
            outcome = dropped(outcome.displacement, *self._loss(touched, done, p_WO_start, t_end),
                              self._protocol.hold_duration)
        return HoldResult(outcome, 0)

    def _touching(self) -> bool:
        return object_in_contact(self._contacts.Eval(self._context), self._object_body.index())

    def _loss(self, touched: int | None, end: int, p_WO_start, t_end: float) -> tuple[float, float]:
        """(lost_at, displacement then) of a drop whose first pass ended ``end`` steps into the
        simulated hold: the hold time of the last state in contact and the object's
        displacement from ``p_WO_start`` there ((0, 0): none). Replays the steps after
        ``touched`` (the last check that saw contact; None: from the start) one at a time;
        leaves the context at ``end`` steps, as the first pass did."""
        h, t0 = self._time_step, self._start.get_time()
        hold_start = t_end - self._protocol.hold_duration
        first = 0 if touched is None else touched
        self._context.SetTimeStateAndParametersFrom(self._start if touched is None else self._touched)
        self._simulator.Initialize(InitializeParams(suppress_initialization_events=True))  # time went back
        loss = (0.0, 0.0)
        for k in range(first, end + 1):
            if k > first:
                self._simulator.AdvanceTo(t0 + (k - 0.5) * h)
            if self._touching():
                p, _ = self._object_state()
                loss = (t0 + k * h - hold_start, float(np.linalg.norm(p - np.asarray(p_WO_start))))
        return loss

    def _object_state(self) -> tuple[np.ndarray, np.ndarray]:
        """p_WO and the object's translational velocity v_WO in W."""
        p = self._plant.EvalBodyPoseInWorld(self._plant_context, self._object_body).translation()
        v = self._plant.EvalBodySpatialVelocityInWorld(self._plant_context, self._object_body).translational()
        return np.array(p), np.array(v)

    def _drop_proved(self, p, v, a, p_start) -> bool:
        s, r = p - self._c_W, p - p_start
        apart = np.linalg.norm(s) > self._R_hand + self._r_object
        beyond = np.linalg.norm(r) > self._protocol.success_displacement
        return bool(apart and beyond and min(s @ v, s @ a, r @ v, r @ a, v @ a) >= 0.0)


def hand_ball_W(plant, scene_graph, plant_context) -> tuple[np.ndarray, float]:
    """(c_W, R): a ball in W that holds every collision geometry of the hand in every joint
    configuration. c_W is the origin of the hand's body welded to the world; R the longest
    chain of joint offsets from it to a body plus that body's farthest geometry point
    (revolute joints keep the offsets' lengths). A hand joint other than revolute or weld is
    a ValueError (no such bound then)."""
    instance = plant.GetModelInstanceByName(HAND_INSTANCE)
    joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
    world = plant.world_body().index()
    mounts = [j for j in joints if j.parent_body().index() == world and j.child_body().model_instance() == instance]
    if len(mounts) != 1 or not isinstance(mounts[0], WeldJoint):
        raise ValueError("hand_ball_W: the hand must hang from one body welded to the world")
    root = mounts[0].child_body()
    reach = {root.index(): 0.0}
    pending = [j for j in joints if j.child_body().model_instance() == instance and j.parent_body().index() != world]
    while pending:
        joint = next((j for j in pending if j.parent_body().index() in reach), None)
        if joint is None:
            raise ValueError("hand_ball_W: a hand body is not connected to the welded root")
        pending.remove(joint)
        if not isinstance(joint, (RevoluteJoint, WeldJoint)):
            raise ValueError(f"hand_ball_W: joint '{joint.name()}' is a {type(joint).__name__}")
        offsets = (np.linalg.norm(joint.frame_on_parent().GetFixedPoseInBodyFrame().translation())
                   + np.linalg.norm(joint.frame_on_child().GetFixedPoseInBodyFrame().translation()))
        reach[joint.child_body().index()] = reach[joint.parent_body().index()] + offsets
    inspector = scene_graph.model_inspector()
    radius = 0.0
    for body_index, chain in reach.items():
        for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
            X_BG = inspector.GetPoseInFrame(geometry)
            radius = max(radius, chain + np.linalg.norm(X_BG.translation()) + _extent(inspector.GetShape(geometry)))
    c_W = plant.EvalBodyPoseInWorld(plant_context, root).translation()
    return np.array(c_W), float(radius)


def _extent(shape) -> float:
    """The largest distance from a shape's frame origin to a point of the shape."""
    if isinstance(shape, Box):
        return float(np.linalg.norm(shape.size()) / 2)
    if isinstance(shape, Capsule):
        return shape.length() / 2 + shape.radius()
    if isinstance(shape, Cylinder):
        return float(np.hypot(shape.length() / 2, shape.radius()))
    if isinstance(shape, Sphere):
        return shape.radius()
    if isinstance(shape, Ellipsoid):
        return max(shape.a(), shape.b(), shape.c())
    raise ValueError(f"hand_ball_W: no extent for a {type(shape).__name__} geometry")
