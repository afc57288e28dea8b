"""Protocol v1's phases on a grasp in MuJoCo: pre-check, settle, close, hold, judge.

The same phases and numbers as protocol v1 (`diagrams.station.config.ProtocolConfig`, read from
the packaged station file), on the MuJoCo scene (`mujoco_judge.model`) instead of Drake:
1. pre-check: a joint outside its limits by more than ``joint_limit_tolerance`` is `invalid`;
   a hand-object overlap deeper than ``max_penetration`` (MuJoCo's contact distance) is
   `penetration`; neither is simulated.
2. settle for ``settle_duration`` with the targets at theta and no load on the object.
3. close: every ``control_period`` the flexion targets move along the hand's closing directions
   at ``closing_speed``; the first contact is the first update at which a joint lags its target
   by more than ``contact_tracking_error`` or a hand geometry touches the object (the skin at
   zero distance: protocol v1's taxel threshold is its reading there); closing ends once every
   joint speed has stayed below ``stall_speed`` for ``stall_duration`` after it, or after
   ``close_max_duration``; the targets then freeze ``squeeze_offset`` beyond the reached angles.
4. hold for ``hold_duration`` with the object's weight m g along -z of O (O at the start of the
   grasp) as a force at its centre of mass (``xfrc_applied``).
5. judge: success iff the object moved at most ``success_displacement`` over the hold, else
   `slipped` when the hand still touches it and `dropped` when not. A state that is not finite,
   or a MuJoCo warning of an unstable step, is `sim_error`.
With ``disturbance=True`` a grasp that held is held again from the same closed state along each
of the six directions of O (protocol v1's disturbance test).
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np

from diagrams.protocol.outcome import (
    DISTURBANCE_DIRECTIONS_O,
    DROPPED,
    INVALID,
    PENETRATION,
    SIM_ERROR,
    SLIPPED,
    SUCCESS,
)
from diagrams.station.config import ProtocolConfig, load_station_config
from hand_models import HandSpec, grasp_to_rigid_transform
from mujoco_judge.model import OBJECT_BODY, compile_scene
from mujoco_judge.settings import JudgeSettings, load_settings
from object_models import ObjectAsset

_UNSTABLE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL)
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class SimulationError(RuntimeError):
    """MuJoCo's step became unstable (a non-finite state, or a warning that it reset the data)."""


@dataclasses.dataclass(frozen=True)
class JudgedGrasp:
    """MuJoCo's verdict on one grasp: the reason (protocol v1's names), the object's displacement
    over the hold (m; NaN when not held), the deepest overlap at q (m), when closing ended (s
    since the start of closing's phase clock; NaN when not closed), the core-seconds of the
    rollout, and with the disturbance test each direction's reason (``robust``: all six held)."""

    reason: str
    displacement: float
    penetration: float
    closed_at: float
    cpu_s: float
    disturbance: dict[str, str] | None = None
    detail: str = ""

    @property
    def success(self) -> bool:
        return self.reason == SUCCESS

    @property
    def robust(self) -> bool | None:
        return None if self.disturbance is None else all(r == SUCCESS for r in self.disturbance.values())


class MujocoRollout:
    """Settle-close-hold rollouts of grasps on one object in MuJoCo (one compiled model, reset per grasp)."""

    def __init__(self, hand: HandSpec, asset: ObjectAsset, settings: JudgeSettings | None = None,
                 protocol: ProtocolConfig | None = None):
        self.hand, self.asset = hand, asset
        self.settings = settings if settings is not None else load_settings()
        self.protocol = protocol if protocol is not None else load_station_config().protocol
        self.model = compile_scene(hand, asset, self.settings)
        self.data = mujoco.MjData(self.model)
        steps = self.protocol.control_period / self.settings.time_step
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError(f"JudgeSettings.time_step {self.settings.time_step}: the control period "
                             f"{self.protocol.control_period} s must be a whole number of steps")
        self._steps_per_update = round(steps)
        self._object = self.model.body(OBJECT_BODY).id
        self._object_qpos = self.model.jnt_qposadr[self.model.joint(OBJECT_BODY).id]
        self._weight = float(self.model.body_mass[self._object]) * self.protocol.gravity
        self._closed_state = np.zeros(mujoco.mj_stateSize(self.model, _STATE))

    def run(self, q, disturbance: bool = False) -> JudgedGrasp:
        """Judges grasp q (29,) under protocol v1's phases in MuJoCo."""
        cpu0 = time.process_time()
        q = np.asarray(q, dtype=float)
        X_OH, theta = grasp_to_rigid_transform(q)
        self._reset(X_OH.inverse(), theta)
        penetration = self._deepest_penetration()
        if self.hand.check_theta(theta, self.protocol.joint_limit_tolerance):
            reason = INVALID
        elif penetration > self.protocol.max_penetration:
            reason = PENETRATION
        else:
            reason = None
        if reason is not None:
            return JudgedGrasp(reason, float("nan"), penetration, float("nan"), time.process_time() - cpu0)
        try:
            closed_at, targets = self._settle_and_close(theta)
            mujoco.mj_getState(self.model, self.data, self._closed_state, _STATE)
            reason, displacement = self._hold_along(DISTURBANCE_DIRECTIONS_O["-z"], targets)
            by_direction = None
            if disturbance:
                by_direction = {"-z": reason}
                for name, d_O in DISTURBANCE_DIRECTIONS_O.items():
                    if name != "-z" and reason == SUCCESS:
                        by_direction[name] = self._hold_along(d_O, targets)[0]
        except SimulationError as error:
            return JudgedGrasp(SIM_ERROR, float("nan"), penetration, float("nan"), time.process_time() - cpu0,
                               detail=str(error))
        return JudgedGrasp(reason, displacement, penetration, closed_at, time.process_time() - cpu0, by_direction)

    def _reset(self, X_WO, theta: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: len(theta)] = theta
        self.data.qpos[self._object_qpos: self._object_qpos + 3] = X_WO.translation()
        mujoco.mju_mat2Quat(self.data.qpos[self._object_qpos + 3: self._object_qpos + 7],
                            X_WO.rotation().matrix().flatten())
        self.data.ctrl[:] = theta
        self._R_WO0 = X_WO.rotation().matrix()
        mujoco.mj_forward(self.model, self.data)

    def _deepest_penetration(self) -> float:
        """The deepest hand-object overlap (m) in the current state, 0 when nothing overlaps
        (only hand-object pairs collide)."""
        return max(0.0, -float(np.min(self.data.contact.dist[: self.data.ncon], initial=0.0)))

    def _touching(self) -> bool:
        return bool(np.any(self.data.contact.dist[: self.data.ncon] < 0.0))

    def _advance(self) -> None:
        """One control period of plant steps; SimulationError when the step became unstable."""
        for _ in range(self._steps_per_update):
            mujoco.mj_step(self.model, self.data)
        unstable = [w.name for w in _UNSTABLE if self.data.warning[w].number > 0]
        if unstable or not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise SimulationError(f"MuJoCo's step became unstable at t = {self.data.time:.3f} s "
                                  f"({', '.join(unstable) or 'a non-finite state'})")

    def _settle_and_close(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        """Phases 2-3 from the reset state: (the time closing ended since the start, the frozen targets)."""
        p, hand = self.protocol, self.hand
        n = len(theta)
        targets, start_targets = theta.copy(), theta.copy()
        close_start = first_contact = slow_since = None
        update = 0
        while True:
            t = update * p.control_period
            if close_start is None and t >= p.settle_duration - 1e-9:
                close_start, start_targets = t, targets.copy()
            if close_start is not None:
                angles, speeds = self.data.qpos[:n], self.data.qvel[:n]
                if first_contact is None and (np.max(np.abs(targets - angles)) > p.contact_tracking_error
                                              or self._touching()):
                    first_contact = t
                if np.all(np.abs(speeds) < p.stall_speed):
                    slow_since = t if slow_since is None else slow_since
                else:
                    slow_since = None
                stalled = (first_contact is not None and slow_since is not None
                           and t - max(first_contact, slow_since) >= p.stall_duration - 1e-9)
                if stalled or t - close_start >= p.close_max_duration - 1e-9:
                    targets = np.clip(angles + p.squeeze_offset * hand.closing_direction, hand.lower, hand.upper)
                    return t, targets
                ramp = p.closing_speed * (t - close_start) * hand.closing_direction
                targets = np.clip(start_targets + ramp, hand.lower, hand.upper)
            self.data.ctrl[:] = targets
            self._advance()
            update += 1

    def _hold_along(self, direction_O, targets: np.ndarray) -> tuple[str, float]:
        """Phases 4-5 from the closed state: (reason, displacement in m) with the weight along
        ``direction_O`` (O at the start of the grasp)."""
        mujoco.mj_setState(self.model, self.data, self._closed_state, _STATE)
        mujoco.mj_forward(self.model, self.data)
        self.data.ctrl[:] = targets
        p_WO_start = self.data.xpos[self._object].copy()
        self.data.xfrc_applied[self._object, :3] = self._weight * (self._R_WO0 @ np.asarray(direction_O))
        try:
            for _ in range(round(self.protocol.hold_duration / self.protocol.control_period)):
                self._advance()
        finally:
            self.data.xfrc_applied[self._object] = 0.0
        displacement = float(np.linalg.norm(self.data.xpos[self._object] - p_WO_start))
        if displacement <= self.protocol.success_displacement:
            return SUCCESS, displacement
        mujoco.mj_forward(self.model, self.data)
        return (SLIPPED if self._touching() else DROPPED), displacement
