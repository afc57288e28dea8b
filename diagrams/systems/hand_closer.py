"""The settle-close-hold controller of protocol v1 as a Drake LeafSystem."""

from __future__ import annotations

import copy
import dataclasses
import enum

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ContactResults, ExternallyAppliedSpatialForce_
from pydrake.systems.framework import LeafSystem

from diagrams.station.config import ProtocolConfig
from diagrams.systems.outcome import DROPPED, PENDING, SLIPPED, SUCCESS, GraspOutcome
from hand_models import HandSpec


class Phase(str, enum.Enum):
    SETTLE = "settle"
    CLOSE = "close"
    HOLD = "hold"
    DONE = "done"


@dataclasses.dataclass
class Progress:
    """The controller's abstract state: where the protocol stands for the current grasp."""

    phase: Phase
    theta_desired: np.ndarray
    hold_direction_W: np.ndarray
    theta_start: np.ndarray | None = None
    close_start: float = float("nan")
    first_contact: float = float("nan")
    slow_since: float = float("nan")
    hold_start: float = float("nan")
    p_WO_hold_start: np.ndarray | None = None
    closed_at: float = float("nan")
    outcome: GraspOutcome | None = None

    def __deepcopy__(self, memo):
        # Drake clones abstract state every step; copying the three arrays is all it takes.
        def copied(array):
            return None if array is None else array.copy()
        return dataclasses.replace(self, theta_desired=self.theta_desired.copy(),
                                   hold_direction_W=self.hold_direction_W.copy(),
                                   theta_start=copied(self.theta_start),
                                   p_WO_hold_start=copied(self.p_WO_hold_start))


class SettleCloseHoldController(LeafSystem):
    """Runs the protocol's phases 2-5 on a position-controlled hand holding one free object.

    Settle (object gravity off, joints held at theta), close (flexion targets move along the
    hand's closing directions until every joint has been slower than ``stall_speed`` for
    ``stall_duration`` after the first hand-object contact, or ``close_max_duration`` has
    passed; then the targets freeze ``squeeze_offset`` beyond the reached angles), hold
    (the object's weight m*g acts on it as an applied force along ``hold_direction_W``),
    judge (success iff the object's displacement over the hold is within
    ``success_displacement``; else ``dropped`` without hand contact, ``slipped`` with it).

    With ``verification=True`` the controller stops after closing and has no
    ``grasp.outcome`` port: a method may read the settled state, never the hold.

    .. pydrake_system::

        name: SettleCloseHoldController
        input_ports:
        - hand.state
        - object.pose
        - contact_results
        output_ports:
        - hand.desired_state
        - object.applied_force
        - grasp.outcome (absent in verification mode; reason 'pending' until judged)

    ``hand.state`` is [theta, theta_dot] in the hand model's joint order, ``object.pose`` is
    X_WO, ``hand.desired_state`` is [theta_desired, 0] for the plant's PD actuators.
    """

    def __init__(self, hand: HandSpec, object_body_index, object_mass: float,
                 protocol: ProtocolConfig, verification: bool = False):
        super().__init__()
        self._hand = hand
        self._object_body_index = object_body_index
        self._weight = object_mass * protocol.gravity
        self._protocol = protocol
        self.verification = verification
        n = len(hand.joint_names)
        self._n = n
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(self.initial_progress(
            hand.open_pose, np.array([0.0, 0.0, -1.0]))))
        self.DeclareVectorInputPort("hand.state", 2 * n)
        self.DeclareAbstractInputPort("object.pose", AbstractValue.Make(RigidTransform()))
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("hand.desired_state", 2 * n, self._calc_desired_state,
                                     {self.abstract_state_ticket(self._state_index)})
        self.DeclareAbstractOutputPort(
            "object.applied_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[float]()]),
            self._calc_applied_force, {self.abstract_state_ticket(self._state_index)})
        if not verification:
            self.DeclareAbstractOutputPort(
                "grasp.outcome", lambda: AbstractValue.Make(GraspOutcome(False, PENDING)),
                self._calc_outcome, {self.abstract_state_ticket(self._state_index)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(protocol.control_period, 0.0, self._update)

    @staticmethod
    def initial_progress(theta: np.ndarray, hold_direction_W: np.ndarray) -> Progress:
        """The state at the start of a grasp: settling at ``theta``."""
        return Progress(phase=Phase.SETTLE, theta_desired=np.array(theta, dtype=float),
                        hold_direction_W=np.array(hold_direction_W, dtype=float))

    def progress(self, context) -> Progress:
        """The controller's state in its own ``context``."""
        return context.get_abstract_state(self._state_index).get_value()

    def set_progress(self, context, progress: Progress) -> None:
        context.get_mutable_abstract_state(self._state_index).set_value(progress)

    def _touching(self, context) -> bool:
        contacts = self.GetInputPort("contact_results").Eval(context)
        for i in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(i)
            if self._object_body_index in (info.bodyA_index(), info.bodyB_index()):
                return True
        return False

    def _update(self, context, state):
        p = copy.deepcopy(self.progress(context))
        t = context.get_time()
        cfg = self._protocol
        if p.phase == Phase.SETTLE and t >= cfg.settle_duration - 1e-9:
            p.phase, p.close_start = Phase.CLOSE, t
            p.theta_start = p.theta_desired.copy()
        if p.phase == Phase.CLOSE:
            self._advance_close(context, p, t)
        elif p.phase == Phase.HOLD and t - p.hold_start >= cfg.hold_duration - 1e-9:
            p.outcome = self._judge(context, p)
            p.phase = Phase.DONE
        state.get_mutable_abstract_state(self._state_index).set_value(p)

    def _advance_close(self, context, p: Progress, t: float) -> None:
        cfg, hand = self._protocol, self._hand
        x = self.GetInputPort("hand.state").Eval(context)
        theta, theta_dot = x[: self._n], x[self._n:]
        if np.isnan(p.first_contact) and self._touching(context):
            p.first_contact = t
        if np.all(np.abs(theta_dot) < cfg.stall_speed):
            p.slow_since = t if np.isnan(p.slow_since) else p.slow_since
        else:
            p.slow_since = float("nan")
        stalled = (not np.isnan(p.first_contact) and not np.isnan(p.slow_since)
                   and t - max(p.first_contact, p.slow_since) >= cfg.stall_duration - 1e-9)
        if stalled or t - p.close_start >= cfg.close_max_duration - 1e-9:
            squeeze = cfg.squeeze_offset * hand.closing_direction
            p.theta_desired = np.clip(theta + squeeze, hand.lower, hand.upper)
            p.closed_at = t
            if self.verification:
                p.phase = Phase.DONE
            else:
                p.phase, p.hold_start = Phase.HOLD, t
                p.p_WO_hold_start = self.GetInputPort("object.pose").Eval(context).translation().copy()
            return
        ramp = cfg.closing_speed * (t - p.close_start) * hand.closing_direction
        p.theta_desired = np.clip(p.theta_start + ramp, hand.lower, hand.upper)

    def _judge(self, context, p: Progress) -> GraspOutcome:
        p_WO = self.GetInputPort("object.pose").Eval(context).translation()
        displacement = float(np.linalg.norm(p_WO - p.p_WO_hold_start))
        if displacement <= self._protocol.success_displacement:
            return GraspOutcome(True, SUCCESS, displacement)
        return GraspOutcome(False, SLIPPED if self._touching(context) else DROPPED, displacement)

    def _calc_desired_state(self, context, output):
        output.SetFromVector(np.concatenate([self.progress(context).theta_desired, np.zeros(self._n)]))

    def _calc_applied_force(self, context, output):
        p = self.progress(context)
        forces = []
        if p.phase == Phase.HOLD:
            force = ExternallyAppliedSpatialForce_[float]()
            force.body_index = self._object_body_index
            force.p_BoBq_B = np.zeros(3)
            force.F_Bq_W = SpatialForce(tau=np.zeros(3), f=self._weight * p.hold_direction_W)
            forces.append(force)
        output.set_value(forces)

    def _calc_outcome(self, context, output):
        outcome = self.progress(context).outcome
        output.set_value(outcome if outcome is not None else GraspOutcome(False, PENDING))
