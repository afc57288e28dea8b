"""Physical verification inside the diagram: the hand closes at each of k candidates, the
settled joint angles and taxel pressures are read from the hand's ports, then the chosen grasp
is executed by the same closer (paper II-D, verification by closing the hand).

`GraspVerification` sequences trials. A trial asks for the palm at a grasp (``palm.request``),
waits until whoever moves the palm reports it there (``palm.reached``: in simulation
`diagrams.pipeline.palm_placement`, on hardware the user's arm) and restarts the `HandCloser`
(`HandCloser.restart`), and lets the closer settle, close and squeeze. The first k trials verify
the candidates of ``grasp.to_verify``; the last executes entry ``rank`` of ``grasp.refined``,
which the refiner computes from the signatures this system reports. Nothing here reads the
object: only ``hand.state``, ``hand.tactile_pressure`` and ``closer.status``.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from diagrams.methods.interface import RankedGrasps
from diagrams.protocol.closer import Phase
from diagrams.protocol.verifier import VerifiedGrasp
from hand_models import GRASP_DIM


class Stage(enum.IntEnum):
    """What the sequencer is doing, as ``verification.status[0]`` reports it."""

    VERIFYING = 0
    EXECUTING = 1
    DONE = 2


@dataclasses.dataclass(frozen=True)
class Trials:
    """The sequencer's state: the stage, the trial asked for (1, 2, ...; trial k + 1 executes),
    the grasp q of that trial, the clock time its closer started (NaN until the palm is
    there) and the signatures read so far (one `VerifiedGrasp` per verified candidate)."""

    stage: Stage
    trial: int
    q: np.ndarray
    started: float
    signatures: tuple[VerifiedGrasp, ...]


class GraspVerification(LeafSystem):
    """Closes the hand at each candidate to verify, reads its signature, then executes.

    .. pydrake_system::

        name: GraspVerification
        input_ports:
        - grasp.to_verify
        - grasp.refined
        - palm.reached
        - closer.status
        - hand.state
        - hand.tactile_pressure
        output_ports:
        - palm.request
        - hand.preshape
        - verification.signatures
        - verification.status
        - execution.closer_status

    ``grasp.to_verify`` is a `RankedGrasps` of the k candidates, in the order to verify;
    ``grasp.refined`` the `RankedGrasps` to execute from (entry ``rank``), read once the k
    signatures are in (it may depend on ``verification.signatures``). ``palm.reached`` (1) is
    the last trial at whose grasp the palm is (0: none yet). ``closer.status``, ``hand.state``
    and ``hand.tactile_pressure`` are the closer's and the hand's ports.

    ``palm.request`` (30) is [trial, q (29)]: the palm pose and preshape the current trial needs,
    q in the object frame O as the cloud shows it. ``hand.preshape`` (20) is q's joints, for the
    closer. ``verification.signatures`` is a tuple of `VerifiedGrasp` (q, the joint angles and
    taxel pressures at the update after the closer closed, ``closed_at`` in s since that trial's
    start; no pre-check: ``penetration`` NaN). ``verification.status`` is [stage (`Stage`),
    trial, number of signatures]. ``execution.closer_status`` is ``closer.status`` during the
    execution trial and [settle, NaN] before, for the hold load and the judge.

    Until `start` asks for the first trial, ``hand.preshape`` is ``rest_preshape`` (the hand
    held safely while a camera is read). The sequencer updates every ``period`` s (the plant's
    time step, so a signature is read at the state the closer's own monitor would read). A
    ``grasp.to_verify`` of none or more than ``max_verify`` grasps is a ValueError naming the port.
    """

    def __init__(self, num_joints: int, num_taxels: int, period: float, max_verify: int, rest_preshape,
                 rank: int = 0):
        super().__init__()
        self._n, self._rank, self._max_verify = int(num_joints), int(rank), int(max_verify)
        if np.shape(rest_preshape) != (num_joints,):
            raise ValueError(f"GraspVerification: rest_preshape must have shape ({num_joints},)")
        empty = RankedGrasps(np.zeros((0, GRASP_DIM)), np.zeros(0))
        self.DeclareAbstractInputPort("grasp.to_verify", AbstractValue.Make(empty))
        self.DeclareAbstractInputPort("grasp.refined", AbstractValue.Make(empty))
        self.DeclareVectorInputPort("palm.reached", 1)
        self.DeclareVectorInputPort("closer.status", 2)
        self.DeclareVectorInputPort("hand.state", 2 * num_joints)
        self.DeclareVectorInputPort("hand.tactile_pressure", num_taxels)
        initial = Trials(Stage.VERIFYING, 1, np.concatenate([np.full(9, np.nan), rest_preshape]), np.nan, ())
        self._state = self.DeclareAbstractState(AbstractValue.Make(initial))
        state_ticket = {self.abstract_state_ticket(self._state)}
        self.DeclareVectorOutputPort("palm.request", 1 + GRASP_DIM, self._calc_request, state_ticket)
        self.DeclareVectorOutputPort("hand.preshape", num_joints, self._calc_preshape, state_ticket)
        self.DeclareAbstractOutputPort("verification.signatures", lambda: AbstractValue.Make(()),
                                       self._calc_signatures, state_ticket)
        self.DeclareVectorOutputPort("verification.status", 3, self._calc_status, state_ticket)
        self.DeclareVectorOutputPort("execution.closer_status", 2, self._calc_execution_status,
                                     {self.abstract_state_ticket(self._state),
                                      self.input_port_ticket(self.GetInputPort("closer.status").get_index())})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def trials(self, context) -> Trials:
        """The sequencer's state in its own ``context``."""
        return context.get_abstract_state(self._state).get_value()

    def _to_verify(self, context) -> np.ndarray:
        q = self.GetInputPort("grasp.to_verify").Eval(context).q
        if not 1 <= len(q) <= self._max_verify:
            raise ValueError(f"GraspVerification grasp.to_verify: {len(q)} grasps; verify 1 to "
                             f"{self._max_verify}")
        return q

    def start(self, context) -> np.ndarray:
        """Asks for trial 1, the first candidate, in the sequencer's ``context``; returns its q.
        Call before ``Simulator.Initialize``, so the closer latches that candidate's preshape."""
        q = np.array(self._to_verify(context)[0])
        context.get_mutable_abstract_state(self._state).set_value(Trials(Stage.VERIFYING, 1, q, np.nan, ()))
        return q

    def _update(self, context, state):
        trials = self.trials(context)
        if trials.stage == Stage.DONE:
            return
        if trials.stage == Stage.EXECUTING and trials.trial == len(trials.signatures):
            self._set(state, Trials(Stage.EXECUTING, trials.trial + 1, self._to_execute(context), np.nan,
                                    trials.signatures))
            return
        if self.GetInputPort("palm.reached").Eval(context)[0] != trials.trial:
            return
        if np.isnan(trials.started):  # the palm has just arrived: the closer starts at this update
            self._set(state, dataclasses.replace(trials, started=context.get_time()))
            return
        phase, closed_at_clock = self.GetInputPort("closer.status").Eval(context)
        if phase != Phase.CLOSED:
            return
        if trials.stage == Stage.EXECUTING:
            self._set(state, dataclasses.replace(trials, stage=Stage.DONE))
            return
        x = self.GetInputPort("hand.state").Eval(context)
        signature = VerifiedGrasp(trials.q.copy(), float("nan"), None, np.array(x[: self._n]),
                                  np.array(self.GetInputPort("hand.tactile_pressure").Eval(context)),
                                  float(closed_at_clock - trials.started))
        signatures = (*trials.signatures, signature)
        to_verify = self._to_verify(context)
        if len(signatures) < len(to_verify):
            self._set(state, Trials(Stage.VERIFYING, trials.trial + 1, to_verify[len(signatures)], np.nan,
                                    signatures))
        else:  # grasp.refined reads the signatures from the next update on: choose then
            self._set(state, dataclasses.replace(trials, stage=Stage.EXECUTING, signatures=signatures))

    def _to_execute(self, context) -> np.ndarray:
        q = self.GetInputPort("grasp.refined").Eval(context).q
        if len(q) <= self._rank:
            raise ValueError(f"GraspVerification grasp.refined: {len(q)} grasps, none at rank {self._rank}")
        return np.array(q[self._rank])

    def executing(self, trials: Trials) -> bool:
        """Whether ``trials`` is in the execution trial with the palm at its grasp."""
        return (trials.stage != Stage.VERIFYING and trials.trial == len(trials.signatures) + 1
                and not np.isnan(trials.started))

    def _set(self, state, trials: Trials) -> None:
        state.get_mutable_abstract_state(self._state).set_value(trials)

    def _calc_request(self, context, output):
        trials = self.trials(context)
        output.SetFromVector(np.concatenate([[trials.trial], trials.q]))

    def _calc_preshape(self, context, output):
        output.SetFromVector(self.trials(context).q[9:])

    def _calc_signatures(self, context, output):
        output.set_value(self.trials(context).signatures)

    def _calc_status(self, context, output):
        trials = self.trials(context)
        output.SetFromVector([int(trials.stage), trials.trial, len(trials.signatures)])

    def _calc_execution_status(self, context, output):
        output.SetFromVector(self.GetInputPort("closer.status").Eval(context) if self.executing(self.trials(context))
                             else [float(Phase.SETTLE), np.nan])
