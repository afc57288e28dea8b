"""The loop that runs a verifying pipeline, and who moves its palm between trials.

There is no arm: whoever moves the palm brings it to each pose the pipeline asks for
(``palm.request``: trial, q with the palm pose X_OH in the object frame O as the cloud shows it)
and answers ``palm.reached``. A palm mover has ``place(root_context, trial, q)``, returning the
hold direction in W for the trial (None on hardware): the station's
`diagrams.station.palm_mover.SimulatedPalm` (simulation: it moves the object for the welded
palm, restoring it or not), or `diagrams.station.palm_lcm.LcmPalm` (a palm moved by whoever
answers on LCM: a user's arm, or ``palmgrasp hand-sim``).

`RunVerifiedGrasp` drives a pipeline built with ``verify`` (`MakeGraspPipeline`) under a
Simulator: it asks for the first trial, answers every request through the palm mover at the
next control tick, restarts the closer there, and stops once the executed grasp has been judged
(simulation) or closed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import EventStatus

from diagrams.pipeline.verification import Stage
from diagrams.protocol.outcome import PENDING


@dataclasses.dataclass(frozen=True)
class VerifiedRun:
    """What `RunVerifiedGrasp` did: the trials placed, the simulated seconds, and the outcome
    (a `GraspOutcome` in simulation, None on hardware)."""

    trials: int
    sim_s: float
    outcome: object


def RunVerifiedGrasp(simulator, pipeline, palm, end_time: float, control_period: float,
                     abort: Callable[[], str | None] | None = None) -> VerifiedRun:
    """Runs ``pipeline`` (built with ``verify``, a subsystem of the simulated diagram or that
    diagram itself) in ``simulator`` from its current context until the executed grasp is
    judged (simulation) or closed (hardware), or ``end_time`` s. ``palm`` has ``place(root_context,
    trial, q)``, returning the hold direction in W for the trial (or None on hardware); requests
    are answered at the first tick of ``control_period`` after they appear, so the closer
    starts at the update at which the palm arrives. ``abort()``, asked after every step, names
    a reason to stop (e.g. the hand's watchdog tripped): a RuntimeError with it."""
    root = simulator.get_mutable_context()
    context = pipeline.GetMyMutableContextFromRoot(root)
    verification, closer = pipeline.GetSubsystemByName("verification"), pipeline.GetSubsystemByName("closer")
    placed = {"trial": 0}
    judged = pipeline.HasOutputPort("grasp.outcome")

    def answer(trial: int, q: np.ndarray) -> None:
        direction_W = palm.place(root, trial, q)
        if direction_W is not None and pipeline.HasInputPort("hold.direction_W"):
            pipeline.GetInputPort("hold.direction_W").FixValue(context, direction_W)
        pipeline.GetInputPort("palm.reached").FixValue(context, [float(trial)])
        closer.restart(closer.GetMyMutableContextFromRoot(root))
        placed["trial"] = trial

    def finished() -> bool:
        if verification.trials(verification.GetMyContextFromRoot(root)).stage != Stage.DONE:
            return False
        return not judged or pipeline.GetOutputPort("grasp.outcome").Eval(context).reason != PENDING

    stopped = {"reason": None}

    def monitor(root_context):
        stopped["reason"] = abort() if abort is not None else None
        if stopped["reason"] is not None:
            return EventStatus.ReachedTermination(verification, stopped["reason"])
        request = pipeline.GetOutputPort("palm.request").Eval(context)
        ticks = root_context.get_time() / control_period
        if int(request[0]) > placed["trial"] and abs(ticks - round(ticks)) < 1e-6:
            return EventStatus.ReachedTermination(verification, "the palm is asked to move")
        if finished():
            return EventStatus.ReachedTermination(verification, "the executed grasp is done")
        return EventStatus.Succeeded()

    answer(1, verification.start(verification.GetMyMutableContextFromRoot(root)))
    simulator.set_monitor(monitor)
    simulator.Initialize()
    while not finished() and root.get_time() < end_time - 1e-9:
        simulator.AdvanceTo(end_time)
        if stopped["reason"] is not None:
            simulator.clear_monitor()
            raise RuntimeError(f"verification stopped at trial {placed['trial']}, t = {root.get_time():.3f} s: "
                               f"{stopped['reason']}")
        request = pipeline.GetOutputPort("palm.request").Eval(context)
        if int(request[0]) > placed["trial"]:
            answer(int(request[0]), np.array(request[1:]))
    simulator.clear_monitor()
    return VerifiedRun(placed["trial"], root.get_time(),
                       pipeline.GetOutputPort("grasp.outcome").Eval(context) if judged else None)


def verification_end_time(config, budget: int) -> float:
    """An upper bound on the simulated seconds a verifying pipeline needs: k + 1 closes at
    their longest and the hold, each placed within two control ticks."""
    protocol = config.protocol
    close = protocol.settle_duration + protocol.close_max_duration + 4 * protocol.control_period
    return math.ceil(((budget + 1) * close + protocol.hold_duration + 0.1) * 10) / 10
