"""Who moves the palm between the trials of a verifying pipeline, and the loop that runs one.

There is no arm: a real user (or their arm) brings the palm to each pose the pipeline asks for
(``palm.request``: trial, q with the palm pose X_OH in the object frame O as the cloud shows it)
and answers ``palm.reached``. In simulation the palm is welded at X_WH = I, so
`SimulatedPalm`, the simulated world's stand-in for an arm, moves the object instead: it sets
the hand to the trial's preshape at rest and the object where that palm pose puts it.

Between closes a real object stays on its table, where the last close left it; ours floats
with gravity off. `SimulatedPalm` keeps the object where the last close moved it (the palm
goes to X_OH relative to where the cloud showed the object, so a moved object is met off the
planned pose), with its velocity zeroed as a table would stop it; ``restore=True`` puts it back
where the cloud shows it before every trial, a simulation idealisation (labelled as such
wherever it is used) under which each trial sees exactly what `GraspVerifier` would. Either
way ``drift`` records how far the object had moved from its observed pose at each placement.

`RunVerifiedGrasp` drives a pipeline built with ``verify`` (`MakeGraspPipeline`) under a
Simulator: it asks for the first trial, answers every request through a palm mover at the next
control tick, and stops once the executed grasp has been judged (simulation) or closed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus

from diagrams.pipeline.verification import Stage
from diagrams.protocol.outcome import PENDING
from diagrams.station.station import OBJECT_INSTANCE, SetGraspInitialState
from hand_models import grasp_to_rigid_transform

HOLD_DIRECTION_O = np.array([0.0, 0.0, -1.0])


@dataclasses.dataclass(frozen=True)
class Drift:
    """How far the object was from its observed pose when a trial's palm was placed: the
    distance (m) and rotation angle (rad) of X_VO, V the frame where the cloud showed O."""

    trial: int
    distance: float
    angle: float


class SimulatedPalm:
    """The simulated world's arm for the simulated station ``station`` (a subsystem of the
    diagram being simulated: a pipeline's ``station``, or a hand-sim's). See the module doc."""

    def __init__(self, station, restore: bool = False):
        self._station, self.restore = station, restore
        plant = station.GetSubsystemByName("plant")
        self._plant, self._object = plant, plant.GetBodyByName(OBJECT_INSTANCE)
        self._rest = plant.CreateDefaultContext()
        self._X_VH: RigidTransform | None = None  # the palm of the last trial, in V
        self.drift: list[Drift] = []

    def place(self, root_context, trial: int, q: np.ndarray) -> np.ndarray:
        """Puts the palm at grasp q for ``trial``; returns the hold direction in W for it
        (-z of O as the object now lies)."""
        station_context = self._station.GetMyMutableContextFromRoot(root_context)
        X_VO = RigidTransform()
        if self._X_VH is not None:
            X_VO = self._X_VH @ self._plant.GetFreeBodyPose(self._plant.GetMyContextFromRoot(root_context),
                                                            self._object)  # X_WH = I
        angle = float(np.arccos(np.clip((np.trace(X_VO.rotation().matrix()) - 1) / 2, -1.0, 1.0)))
        self.drift.append(Drift(trial, float(np.linalg.norm(X_VO.translation())), angle))
        # The plant's state beyond q and v (the previous step's contact data, for its lagged
        # contact approximation and sampled outputs) is that of a world at rest, as at t = 0.
        plant_context = self._plant.GetMyMutableContextFromRoot(root_context)
        plant_context.get_mutable_discrete_state().SetFrom(self._rest.get_discrete_state())
        plant_context.get_mutable_abstract_state().SetFrom(self._rest.get_abstract_state())
        X_OH, theta = grasp_to_rigid_transform(np.asarray(q, dtype=float))
        moved = self._X_VH is not None and not self.restore
        X_OH_now = X_VO.inverse() @ X_OH if moved else X_OH  # the palm in O as the object now lies
        SetGraspInitialState(self._station, station_context, X_OH_now, theta)
        self._X_VH = X_OH
        return X_OH_now.inverse().rotation().matrix() @ HOLD_DIRECTION_O


@dataclasses.dataclass(frozen=True)
class VerifiedRun:
    """What `RunVerifiedGrasp` did: the trials placed, the simulated seconds, and the outcome
    (a `GraspOutcome` in simulation, None on hardware)."""

    trials: int
    sim_s: float
    outcome: object


def RunVerifiedGrasp(simulator, pipeline, palm, end_time: float, control_period: float) -> VerifiedRun:
    """Runs ``pipeline`` (built with ``verify``, a subsystem of the simulated diagram or that
    diagram itself) in ``simulator`` from its current context until the executed grasp is
    judged (simulation) or closed (hardware), or ``end_time`` s. ``palm`` has ``place(root_context,
    trial, q)``, returning the hold direction in W for the trial (or None on hardware); requests
    are answered at the first tick of ``control_period`` after they appear, so the closer
    starts at the update at which the palm arrives."""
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

    def monitor(root_context):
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
