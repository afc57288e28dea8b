"""The protocol's judge (simulation only): the object's displacement over the hold to an outcome."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

from diagrams.protocol.closer import Phase
from diagrams.protocol.outcome import DROPPED, PENDING, SLIPPED, SUCCESS, GraspOutcome, dropped
from diagrams.station.config import ProtocolConfig

_CLOSED = int(Phase.CLOSED)

# The judge's discrete state: p_WO sampled at its last update before the hold (3), p_WO at the
# start of the hold (3), whether the hold has started, the verdict (an index into VERDICTS,
# -1 while pending), the displacement over the hold (m), when the hand closed (s), and what a
# drop reports: the hold time of the last update at which the hand touched the object (s, -1
# while none) and the object's displacement from the hold's start then (m).
SAMPLE, HOLD_START, STARTED, VERDICT, DISPLACEMENT, CLOSED_AT = slice(0, 3), slice(3, 6), 6, 7, 8, 9
LAST_CONTACT, LAST_CONTACT_DISPLACEMENT = 10, 11
VERDICTS = (SUCCESS, SLIPPED, DROPPED)


class GraspJudge(LeafSystem):
    """Judges the hold: success iff the object moved at most ``success_displacement`` from
    where it was when the hand closed, after ``hold_duration``; else ``dropped`` without
    hand-object contact, ``slipped`` with it (protocol v1, phase 5).

    .. pydrake_system::

        name: GraspJudge
        input_ports:
        - closer.status
        - object.state
        - contact_results
        output_ports:
        - grasp.outcome

    ``closer.status`` is the `HandCloser`'s [phase, closed_at]; ``object.state`` the object's
    true free-body state [q_WO (4), p_WO (3), w_WO (3), v_WO (3)] and ``contact_results``
    the plant's, which only a simulator has. The judge samples p_WO at the closer's period
    until the hand has closed, so the hold starts from the position at the update at which
    the closer closed. Through the hold it only notes, at each update, whether the hand
    touches the object (for what a drop reports: when contact was lost, to the closer's
    period, and the displacement then; the verdict never reads it). ``grasp.outcome`` is a
    `GraspOutcome`, reason 'pending' until judged.
    """

    def __init__(self, object_body_index, protocol: ProtocolConfig):
        super().__init__()
        self._object_body_index = object_body_index
        self._protocol = protocol
        initial = np.zeros(12)
        initial[VERDICT] = initial[LAST_CONTACT] = -1
        self._state_index = self.DeclareDiscreteState(BasicVector(initial))
        self.DeclareVectorInputPort("closer.status", 2)
        self.DeclareVectorInputPort("object.state", 13)
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareAbstractOutputPort("grasp.outcome", lambda: AbstractValue.Make(GraspOutcome(False, PENDING)),
                                       self._calc_outcome, {self.discrete_state_ticket(self._state_index)})
        # An unrestricted update, like the closer's: it reads the state before the plant steps.
        self.DeclarePeriodicUnrestrictedUpdateEvent(protocol.control_period, 0.0, self._update)

    def outcome(self, context) -> GraspOutcome | None:
        """The verdict in the judge's ``context``, None while pending."""
        x = context.get_discrete_state(self._state_index).get_value()
        if x[VERDICT] < 0:
            return None
        reason = VERDICTS[int(x[VERDICT])]
        if reason == DROPPED:
            return dropped(float(x[DISPLACEMENT]), max(float(x[LAST_CONTACT]), 0.0),
                           float(x[LAST_CONTACT_DISPLACEMENT]), self._protocol.hold_duration)
        return GraspOutcome(reason == SUCCESS, reason, float(x[DISPLACEMENT]))

    def _update(self, context, state):
        x = context.get_discrete_state(self._state_index).get_value()
        if x[VERDICT] >= 0:
            return
        x = x.copy()

        def touching():
            return object_in_contact(self.GetInputPort("contact_results").Eval(context), self._object_body_index)

        if x[STARTED] and context.get_time() - x[CLOSED_AT] < self._protocol.hold_duration - 1e-9:
            self._note_contact(context, x, touching)  # holding: only what a drop reports
            state.get_mutable_discrete_state(self._state_index).SetFromVector(x)
            return
        phase, closed_at = self.GetInputPort("closer.status").Eval(context)
        hold_over = phase == _CLOSED and context.get_time() - closed_at >= self._protocol.hold_duration - 1e-9
        p_WO = self.GetInputPort("object.state").Eval(context)[4:7]
        if phase != _CLOSED:
            x[SAMPLE] = p_WO
        elif not x[STARTED]:
            x[HOLD_START], x[STARTED], x[CLOSED_AT] = x[SAMPLE], 1.0, closed_at
            if not hold_over:
                self._note_contact(context, x, touching)
        if hold_over:
            outcome = hold_verdict(p_WO, x[HOLD_START], self._protocol, touching)
            x[VERDICT], x[DISPLACEMENT] = VERDICTS.index(outcome.reason), outcome.displacement
        state.get_mutable_discrete_state(self._state_index).SetFromVector(x)

    def _note_contact(self, context, x, touching) -> None:
        """Notes in ``x`` the hold time and displacement of this update if the hand touches the object."""
        if touching():
            p_WO = self.GetInputPort("object.state").Eval(context)[4:7]
            x[LAST_CONTACT] = context.get_time() - x[CLOSED_AT]
            x[LAST_CONTACT_DISPLACEMENT] = np.linalg.norm(p_WO - x[HOLD_START])

    def hold_start(self, context) -> np.ndarray:
        """p_WO where the hold starts (3): the object's position at the update at which the
        closer closed, once the hand has closed (before that, the latest sample)."""
        x = context.get_discrete_state(self._state_index).get_value()
        return np.array(x[HOLD_START] if x[STARTED] else x[SAMPLE])

    def _calc_outcome(self, context, output):
        outcome = self.outcome(context)
        output.set_value(outcome if outcome is not None else GraspOutcome(False, PENDING))


def hold_verdict(p_WO: np.ndarray, p_WO_start: np.ndarray, protocol: ProtocolConfig, touching) -> GraspOutcome:
    """Phase 5: success iff the object moved at most ``success_displacement`` from
    ``p_WO_start`` to ``p_WO``; else ``slipped`` when ``touching()`` (the hand still touches
    the object, asked only then) and ``dropped`` when not. What a drop reports besides (when
    contact was lost) is its caller's, who tracked the contact through the hold."""
    displacement = float(np.linalg.norm(np.asarray(p_WO) - np.asarray(p_WO_start)))
    if displacement <= protocol.success_displacement:
        return GraspOutcome(True, SUCCESS, displacement)
    return GraspOutcome(False, SLIPPED if touching() else DROPPED, displacement)


def object_in_contact(contacts: ContactResults, object_body_index) -> bool:
    """Whether any point contact of ``contacts`` involves the object's body."""
    for i in range(contacts.num_point_pair_contacts()):
        info = contacts.point_pair_contact_info(i)
        if object_body_index in (info.bodyA_index(), info.bodyB_index()):
            return True
    return False
