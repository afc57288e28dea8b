"""The palm over LCM: a station asks for the palm at a pose, whoever moves it answers.

The palm hand has no arm. Before each trial `LcmPalm` (the station's side, `palmgrasp pick`)
publishes an ``lcmt_palmhand_palm`` request on ``PALM_REQUEST_CHANNEL`` (trial, X_WH in the
world frame W of the camera's cloud, the preshape) and waits until the same trial comes back
on ``PALM_REACHED_CHANNEL``. A user's arm driver answers once the palm is there;
`HandSimPalm` is ``palmgrasp hand-sim``'s answer: its simulated world moves the object for the
welded palm (`diagrams.station.palm_mover.SimulatedPalm`), sets the joints to the preshape and
its command receiver to hold them, then answers.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from diagrams.station.lcmtypes.palmgrasp_lcm import lcmt_palmhand_palm
from diagrams.station.palm_mover import SimulatedPalm
from hand_models import grasp_to_rigid_transform

PALM_REQUEST_CHANNEL = "PALMHAND_PALM_REQUEST"
PALM_REACHED_CHANNEL = "PALMHAND_PALM_REACHED"
PALM_TIMEOUT = 30.0  # wall s to wait for an answer


def palm_message(trial: int, X_WH: RigidTransform, theta: np.ndarray, utime: int = 0) -> lcmt_palmhand_palm:
    """The message for ``trial``: the palm at X_WH with the joints at ``theta``."""
    message = lcmt_palmhand_palm()
    message.utime, message.trial = int(utime), int(trial)
    message.p_WH = X_WH.translation().tolist()
    message.quaternion_WH = X_WH.rotation().ToQuaternion().wxyz().tolist()
    message.num_joints, message.theta = len(theta), np.asarray(theta, dtype=float).tolist()
    return message


def palm_pose(message: lcmt_palmhand_palm, num_joints: int, channel: str) -> tuple[RigidTransform, np.ndarray]:
    """(X_WH, theta) of a message; a ValueError naming ``channel`` where the quaternion is not
    a unit one, a number is not finite or the joint count is not the hand's."""
    values = np.array([*message.p_WH, *message.quaternion_WH, *message.theta], dtype=float)
    if message.num_joints != num_joints or len(message.theta) != num_joints:
        raise ValueError(f"lcmt_palmhand_palm on {channel}: {message.num_joints} joints, the hand has {num_joints}")
    if not np.isfinite(values).all():
        raise ValueError(f"lcmt_palmhand_palm on {channel}: trial {message.trial} has non-finite numbers")
    wxyz = np.array(message.quaternion_WH, dtype=float)
    if abs(np.linalg.norm(wxyz) - 1.0) > 1e-6:
        raise ValueError(f"lcmt_palmhand_palm on {channel}: quaternion_WH of norm {np.linalg.norm(wxyz):.6f}, "
                         f"not a unit quaternion")
    return RigidTransform(RotationMatrix(Quaternion(wxyz)), message.p_WH), np.array(message.theta, dtype=float)


class LcmPalm:
    """The station's palm mover over LCM (``place(root_context, trial, q)``, as
    `diagrams.pipeline.palm_placement.RunVerifiedGrasp` calls it): grasps q are in the cloud
    frame K, at ``X_WK`` in W. ``lcm`` is the station's DrakeLcm; ``timeout`` the wall seconds
    to wait for an answer (a TimeoutError naming the channel). ``seconds`` holds each
    placement's wall time."""

    def __init__(self, lcm, X_WK: RigidTransform, timeout: float = PALM_TIMEOUT):
        self._lcm, self._X_WK, self._timeout = lcm, X_WK, timeout
        self._reached = 0
        self.seconds: list[float] = []
        lcm.Subscribe(PALM_REACHED_CHANNEL, self._on_reached)

    def _on_reached(self, data: bytes) -> None:
        self._reached = max(self._reached, lcmt_palmhand_palm.decode(data).trial)

    def place(self, root_context, trial: int, q: np.ndarray) -> None:
        X_KH, theta = grasp_to_rigid_transform(np.asarray(q, dtype=float))
        return self.place_palm(root_context, trial, X_KH, theta)

    def place_palm(self, root_context, trial: int, X_KH: RigidTransform, theta: np.ndarray) -> None:
        """Asks for the palm at X_KH (in K) with the joints at ``theta`` and waits for the answer."""
        start = time.monotonic()
        message = palm_message(trial, self._X_WK @ X_KH, theta, int(root_context.get_time() * 1e6))
        self._lcm.Publish(PALM_REQUEST_CHANNEL, message.encode())
        while self._reached < trial:
            if time.monotonic() - start > self._timeout:
                raise TimeoutError(f"palm: no answer to trial {trial} on {PALM_REACHED_CHANNEL} within "
                                   f"{self._timeout:g} s (request on {PALM_REQUEST_CHANNEL}); is an arm driver or "
                                   f"`palmgrasp hand-sim` on this LCM bus?")
            self._lcm.HandleSubscriptions(10)
        self.seconds.append(time.monotonic() - start)
        return None


class HandSimPalm:
    """``palmgrasp hand-sim``'s answer to palm requests on ``lcm``, for the hand-sim diagram
    ``hand_sim`` (`MakeHandSim`) whose object was seen at ``X_WO0``: `answer` applies the latest
    request to its simulated world in ``root_context`` and publishes the answer. Requests are
    only collected by the bus's subscription handling; with ``context`` given, each is answered
    at once (one process driving both sides, between simulation steps). A hand-sim serves one
    pick: a request for a trial it has answered already (a second pick starts again at trial 1)
    is not answered and goes to ``refused`` (the trial numbers), since its world is where the
    last pick left it and its cameras saw that."""

    def __init__(self, hand_sim, lcm, X_WO0: RigidTransform, num_joints: int, restore: bool = False, context=None):
        self._hand_sim, self._lcm, self._n, self.context = hand_sim, lcm, num_joints, context
        self.palm = SimulatedPalm(hand_sim.GetSubsystemByName("station"), restore=restore, X_VO0=X_WO0)
        self._receiver = hand_sim.GetSubsystemByName("command_receiver")
        self._pending: lcmt_palmhand_palm | None = None
        self._answered = 0
        self.refused: list[int] = []
        lcm.Subscribe(PALM_REQUEST_CHANNEL, self._on_request)

    @property
    def answered(self) -> int:
        """The last trial answered (0 before the first)."""
        return self._answered

    def _on_request(self, data: bytes) -> None:
        message = lcmt_palmhand_palm.decode(data)
        if message.trial <= self._answered:
            self.refused.append(message.trial)
            return
        self._pending = message
        if self.context is not None:
            self.answer(self.context)

    def answer(self, root_context) -> bool:
        """Moves the palm for the pending request, if any, and answers it; whether it did."""
        if self._pending is None:
            return False
        message, self._pending = self._pending, None
        X_WH, theta = palm_pose(message, self._n, PALM_REQUEST_CHANNEL)
        self.palm.place_palm(root_context, message.trial, X_WH, theta)
        self._receiver.hold(self._receiver.GetMyMutableContextFromRoot(root_context), theta)
        self._answered = message.trial
        reply = palm_message(message.trial, X_WH, theta, int(root_context.get_time() * 1e6))
        self._lcm.Publish(PALM_REACHED_CHANNEL, reply.encode())
        return True
