"""The simulated world's stand-in for an arm: it brings the palm to a pose by moving the object.

The palm hand has no arm; in simulation its palm is welded at X_WH = I, so `SimulatedPalm`
moves the object instead: for a palm pose X_VH in a frame V where the object was seen at rest
(at X_VO0), it sets the hand to the preshape at rest and the object at X_HO = X_VH^-1 X_VO.

Between closes a real object stays on its table, where the last close left it; ours floats
with gravity off. By default X_VO is where the last close moved the object (the palm goes to
its pose relative to where the object was seen, so a moved object is met off the planned pose),
its velocity zeroed as a table would stop it; ``restore=True`` puts it back at X_VO0 before every
trial, a simulation idealisation (to be labelled as such wherever it is used) under which each
trial sees exactly what `diagrams.protocol.verifier.GraspVerifier` would. Either way ``drift``
records how far the object had moved from X_VO0 at each placement.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform

from diagrams.station.station import OBJECT_INSTANCE, SetGraspInitialState
from hand_models import grasp_to_rigid_transform

HOLD_DIRECTION_O = np.array([0.0, 0.0, -1.0])


@dataclasses.dataclass(frozen=True)
class Drift:
    """How far the object was from where it was seen when a trial's palm was placed: the
    distance (m) and rotation angle (rad) of X_VO0^-1 X_VO."""

    trial: int
    distance: float
    angle: float


class SimulatedPalm:
    """The arm stand-in for the simulated station ``station`` (a subsystem of the diagram being
    simulated: a pipeline's ``station``, or a hand-sim's) and the object seen at ``X_VO0``
    (default: V is the object frame O as seen). See the module doc."""

    def __init__(self, station, restore: bool = False, X_VO0: RigidTransform | None = None):
        self._station, self.restore, self._X_VO0 = station, restore, X_VO0
        plant = station.GetSubsystemByName("plant")
        self._plant, self._object = plant, plant.GetBodyByName(OBJECT_INSTANCE)
        self._rest = plant.CreateDefaultContext()
        self._X_VH: RigidTransform | None = None  # the palm of the last trial, in V
        self.drift: list[Drift] = []

    def object_pose(self, root_context) -> RigidTransform:
        """X_VO: where the object is now in V (before the first trial: where it was seen), as
        the next trial meets it unless ``restore``; what a camera would see (the simulated
        truth, for the simulated camera only)."""
        if self._X_VH is None:
            return RigidTransform() if self._X_VO0 is None else self._X_VO0
        return self._X_VH @ self._plant.GetFreeBodyPose(self._plant.GetMyContextFromRoot(root_context),
                                                        self._object)  # X_WH = I

    def place(self, root_context, trial: int, q: np.ndarray) -> np.ndarray:
        """`place_palm` at grasp q (29): the palm pose X_VH and preshape it holds."""
        X_VH, theta = grasp_to_rigid_transform(np.asarray(q, dtype=float))
        return self.place_palm(root_context, trial, X_VH, theta)

    def place_palm(self, root_context, trial: int, X_VH: RigidTransform, theta: np.ndarray) -> np.ndarray:
        """Puts the palm at X_VH with the joints at ``theta`` (at rest) for ``trial``; returns
        the hold direction in W for the trial (-z of O as the object now lies)."""
        X_VO = self._X_VO0  # None: the object at V's origin, exactly
        X_VO_now = self.object_pose(root_context)
        X_O0O = X_VO_now if X_VO is None else X_VO.inverse() @ X_VO_now
        angle = float(np.arccos(np.clip((np.trace(X_O0O.rotation().matrix()) - 1) / 2, -1.0, 1.0)))
        self.drift.append(Drift(trial, float(np.linalg.norm(X_O0O.translation())), angle))
        if not self.restore:
            X_VO = X_VO_now
        # The plant's state beyond q and v (the last step's contact data, for its lagged contact
        # approximation and sampled outputs) is that of a world at rest, as at t = 0.
        plant_context = self._plant.GetMyMutableContextFromRoot(root_context)
        plant_context.get_mutable_discrete_state().SetFrom(self._rest.get_discrete_state())
        plant_context.get_mutable_abstract_state().SetFrom(self._rest.get_abstract_state())
        X_OH = X_VH if X_VO is None else X_VO.inverse() @ X_VH  # the palm in O as the object now lies
        SetGraspInitialState(self._station, self._station.GetMyMutableContextFromRoot(root_context), X_OH,
                             np.asarray(theta, dtype=float))
        self._X_VH = X_VH
        return X_OH.inverse().rotation().matrix() @ HOLD_DIRECTION_O
