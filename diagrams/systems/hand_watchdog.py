"""The hand-driver watchdog of a hand over LCM: it turns the desired state into the joint
command (finite, clipped into the joint limits), and holds the hand at a finite pose when its
status stops arriving, arrives malformed, non-finite or beyond the limits, its tactile message
arrives malformed or non-finite, or the desired state is not finite."""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from drake import lcmt_allegro_command, lcmt_allegro_status
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

_log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class HandFault:
    """What ``hand.fault`` reports: ``active`` while the watchdog holds the hand (or, before
    any status, while none has come within the timeout); ``reason`` says why in words;
    ``since`` is the diagram time (s) the fault began (NaN while inactive)."""

    active: bool = False
    reason: str = ""
    since: float = math.nan


NO_FAULT = HandFault()


STATUS_LIMIT_TOLERANCE = 0.05  # rad a measured angle may lie beyond a joint limit before the status is bad


def _joints_outside(theta: np.ndarray, lower: np.ndarray, upper: np.ndarray, tol: float, names) -> str:
    bad = np.flatnonzero(~((theta >= lower - tol) & (theta <= upper + tol)))
    shown = ", ".join(f"{names[i] if names else i} {theta[i]:.3f}" for i in bad[:3])
    return shown + (f" and {len(bad) - 3} more" if len(bad) > 3 else "")


def count_at(bad: np.ndarray, unit: str, names=()) -> str:
    """"N unit(s) (i, j, k, ...)" of the ``bad`` indices, by name where ``names`` are given."""
    shown = ", ".join(str(names[i]) if names else str(i) for i in bad[:3])
    return f"{len(bad)} {unit}(s) ({shown}{', ...' if len(bad) > 3 else ''})"


def status_problem(status: lcmt_allegro_status, num_joints: int, channel: str, lower=None, upper=None,
                   tolerance: float = STATUS_LIMIT_TOLERANCE, joint_names=()) -> str | None:
    """Why ``status`` is not a usable hand status, in words naming ``channel``; None where it is
    one. A usable status has ``num_joints`` joints and that many measured positions and
    estimated velocities, all finite, and every position within [``lower`` - ``tolerance``,
    ``upper`` + ``tolerance``] (rad; no bound where ``lower``/``upper`` is None). The empty
    message a subscriber holds before any has arrived (``num_joints`` = 0) is not usable either:
    "no status yet" (test for it with ``status.num_joints == 0`` first)."""
    if status.num_joints == 0:
        return f"lcmt_allegro_status on {channel}: no status yet"
    if status.num_joints != num_joints:
        return f"lcmt_allegro_status on {channel}: num_joints is {status.num_joints}, the hand has {num_joints} joints"
    for field in ("joint_position_measured", "joint_velocity_estimated"):
        values = getattr(status, field)
        if len(values) != num_joints:
            return (f"lcmt_allegro_status on {channel}: {field} has {len(values)} entries, num_joints is "
                    f"{num_joints}")
        values = np.asarray(values, dtype=float)
        if not np.isfinite(values).all():
            bad = count_at(np.flatnonzero(~np.isfinite(values)), "joint", joint_names)
            return f"lcmt_allegro_status on {channel}: {field} is not finite at {bad}"
    theta = np.asarray(status.joint_position_measured, dtype=float)
    lo = np.full(num_joints, -np.inf) if lower is None else np.asarray(lower, dtype=float)
    hi = np.full(num_joints, np.inf) if upper is None else np.asarray(upper, dtype=float)
    if not ((theta >= lo - tolerance) & (theta <= hi + tolerance)).all():
        return (f"lcmt_allegro_status on {channel}: joint_position_measured more than {tolerance:g} rad beyond "
                f"the joint limits at {_joints_outside(theta, lo, hi, tolerance, joint_names)}")
    return None


@dataclasses.dataclass(frozen=True)
class WatchdogState:
    """The watchdog's abstract state (times in s of the diagram's clock).

    ``start``: the time of its first update (NaN before); ``received``: whether a usable status
    has arrived; ``last_utime``/``last_change``: the newest usable status's utime and when it
    was seen; ``measured``: that status's joint positions (finite, near the limits);
    ``hold``: the positions commanded while tripped (None while not); ``clipping``: whether
    the desired state lay beyond the joint limits at the last update (logged once per
    episode); ``fault``: what ``hand.fault`` reports."""

    start: float = math.nan
    received: bool = False
    last_utime: int = 0
    last_change: float = math.nan
    measured: np.ndarray | None = None
    hold: np.ndarray | None = None
    clipping: bool = False
    fault: HandFault = NO_FAULT

    @property
    def tripped(self) -> bool:
        return self.hold is not None


class HandWatchdog(LeafSystem):
    """Sends ``hand.desired_state``'s positions as the hand's command while the hand's status
    keeps coming and is usable; holds the hand at a finite pose when it stops or goes bad.

    .. pydrake_system::

        name: HandWatchdog
        input_ports:
        - hand.desired_state
        - hand.status
        - hand.tactile_problem (with tactile=True)
        output_ports:
        - hand.command
        - hand.fault

    ``hand.desired_state`` is [theta_desired (n), theta_dot_desired (n)] in the hand model's
    joint order (velocities are not sent); ``hand.status`` the newest ``lcmt_allegro_status``
    (an LcmSubscriberSystem's output: the empty message until one has arrived);
    ``hand.tactile_problem``, declared where ``tactile``, is why the hand's newest tactile
    message is not usable, in words ("" while it is, or before one has arrived; the tactile
    receiver's output of the same name).
    ``hand.command`` is the ``lcmt_allegro_command`` to publish (utime: the diagram time in
    us; positions only, ``num_torques`` = 0). ``hand.fault`` is a `HandFault`.

    The joint limits are ``lower`` and ``upper`` (rad; the hand's, ``HandSpec.lower`` /
    ``upper``; unbounded where None). Commands: the desired positions are clipped into the
    limits (a desired state beyond them is logged once at WARNING, not a fault); a desired
    state that is not finite (NaN or inf) is never sent: the command holds instead (below)
    and the watchdog trips at its next update. Every command it sends is finite and within
    the limits.

    Every ``period`` s (a periodic unrestricted update) the watchdog reads the status. It
    trips when

    - the status's utime has not changed for longer than ``timeout`` s of diagram time;
    - the status is not usable (`status_problem`: the wrong number of joints or entries, a
      position or velocity that is not finite, a position more than ``limit_tolerance`` rad
      beyond a limit): a malformed status is a fault, never an exception;
    - ``hand.tactile_problem`` is not empty: the refiner would judge a grasp on a reading
      the hand did not take;
    - the desired state is not finite (while a status is being received).

    Tripped, the command holds a finite pose whatever the desired state: ``safe_position``
    where one is given, else the joint positions of the last usable status (latched at the
    trip, clipped into the limits), else, where no usable status ever came,
    ``rest_position`` (default: zeros clipped into the limits; the hardware station passes
    the hand's open pose clipped into the limits). ``hand.fault`` says why. A trip is latched:
    it holds even when good status comes back, until ``Reset`` (or a fresh context), because
    a hand that lost its link may be anywhere and the desired state may be stale; a person
    decides when to go on.

    Before any status has arrived the command is empty (``num_joints`` = 0, which a hand
    ignores), or ``safe_position`` where one is given; once ``timeout`` s have passed without
    one, ``hand.fault`` is active ("no status ever received"), not latched: there is nothing
    to hold, and the first status clears it. Each fault is logged once at WARNING.
    """

    def __init__(self, num_joints: int, period: float, timeout: float, safe_position=(),
                 channel: str = "status", lower=None, upper=None, rest_position=None,
                 limit_tolerance: float = STATUS_LIMIT_TOLERANCE, joint_names=(), tactile: bool = False):
        super().__init__()
        if not period > 0 or not timeout > 0:
            raise ValueError(f"HandWatchdog: period ({period}) and timeout ({timeout}) must be positive")
        if not limit_tolerance >= 0:
            raise ValueError(f"HandWatchdog: limit_tolerance ({limit_tolerance}) must be >= 0")
        n = num_joints
        self._lower = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float).reshape(-1)
        self._upper = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float).reshape(-1)
        if self._lower.shape != (n,) or self._upper.shape != (n,) or not (self._lower <= self._upper).all():
            raise ValueError(f"HandWatchdog: lower and upper must be {n} limits with lower <= upper")
        safe = np.asarray(safe_position, dtype=float).reshape(-1)
        if safe.size not in (0, num_joints):
            raise ValueError(f"HandWatchdog: safe_position has {safe.size} angles, the hand has {num_joints} joints")
        if safe.size and not (np.isfinite(safe).all() and (safe >= self._lower).all() and (safe <= self._upper).all()):
            raise ValueError("HandWatchdog: safe_position must be finite and within the joint limits")
        rest = np.zeros(n) if rest_position is None else np.asarray(rest_position, dtype=float).reshape(-1)
        if rest.shape != (n,) or not np.isfinite(rest).all():
            raise ValueError(f"HandWatchdog: rest_position must be {n} finite angles")
        self._n, self._timeout, self._channel = num_joints, timeout, channel
        self._tolerance, self._names = float(limit_tolerance), tuple(joint_names)
        self._tactile = tactile
        self._safe = safe.copy() if safe.size else None
        self._rest = np.clip(rest, self._lower, self._upper)
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(WatchdogState()))
        self.DeclareVectorInputPort("hand.desired_state", 2 * num_joints)
        self.DeclareAbstractInputPort("hand.status", AbstractValue.Make(lcmt_allegro_status()))
        if tactile:
            self.DeclareAbstractInputPort("hand.tactile_problem", AbstractValue.Make(""))
        state = self.abstract_state_ticket(self._state_index)
        self.DeclareAbstractOutputPort(
            "hand.command", lambda: AbstractValue.Make(lcmt_allegro_command()), self._calc_command,
            {state, self.input_port_ticket(self.GetInputPort("hand.desired_state").get_index()), self.time_ticket()})
        self.DeclareAbstractOutputPort("hand.fault", lambda: AbstractValue.Make(NO_FAULT), self._calc_fault, {state})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    @property
    def rest_position(self) -> np.ndarray:
        """The pose held on a trip where no usable status ever came and no safe_position is given."""
        return self._rest.copy()

    def watchdog_state(self, context) -> WatchdogState:
        """The state in the watchdog's own ``context``."""
        return context.get_abstract_state(self._state_index).get_value()

    def Reset(self, root_context) -> None:
        """Clears a trip (and everything seen) in the diagram context ``root_context``: the
        next status arms the watchdog again."""
        self.GetMyMutableContextFromRoot(root_context).get_mutable_abstract_state(
            self._state_index).set_value(WatchdogState())

    def _hold(self, s: WatchdogState) -> tuple[np.ndarray, str]:
        """The finite pose to hold in state ``s`` and its name."""
        if self._safe is not None:
            return self._safe.copy(), "safe"
        if s.measured is not None:
            return np.clip(s.measured, self._lower, self._upper), "last measured"
        return self._rest.copy(), "rest"

    def _tactile_fault(self, context) -> str | None:
        problem = self.GetInputPort("hand.tactile_problem").Eval(context) if self._tactile else ""
        return f"bad tactile: {problem}" if problem else None

    def _trip(self, s: WatchdogState, t: float, why: str) -> WatchdogState:
        hold, name = self._hold(s)
        reason = f"{why}; holding the {name} position"
        _log.warning("hand watchdog tripped at t = %.3f s: %s", t, reason)
        return dataclasses.replace(s, hold=hold, fault=HandFault(True, reason, t))

    def _update(self, context, state):
        s = self.watchdog_state(context)
        t = context.get_time()
        s = dataclasses.replace(s, start=t) if math.isnan(s.start) else s
        status = self.GetInputPort("hand.status").Eval(context)
        problem = None if status.num_joints == 0 else status_problem(
            status, self._n, self._channel, self._lower, self._upper, self._tolerance, self._names)
        problem = f"bad status: {problem}" if problem else self._tactile_fault(context)
        fresh = status.num_joints != 0 and problem is None and (not s.received or status.utime != s.last_utime)
        if problem is not None:
            if not s.tripped:
                s = self._trip(s, t, problem)
        elif fresh:
            measured = np.array(status.joint_position_measured, dtype=float)
            if not s.received and s.fault.active:
                _log.info("hand watchdog: first status on %s at t = %.3f s; fault cleared", self._channel, t)
            s = dataclasses.replace(s, received=True, last_utime=status.utime, last_change=t, measured=measured,
                                    fault=s.fault if s.tripped else NO_FAULT)
        elif not s.tripped:
            waited = t - (s.last_change if s.received else s.start)
            if waited > self._timeout and not s.fault.active:
                if s.received:
                    s = self._trip(s, t, f"no status on {self._channel} for {waited:.3f} s "
                                         f"(timeout {self._timeout:g} s)")
                else:
                    reason = (f"no status ever received on {self._channel} in {waited:.3f} s "
                              f"(timeout {self._timeout:g} s)")
                    _log.warning("hand watchdog fault at t = %.3f s: %s", t, reason)
                    s = dataclasses.replace(s, fault=HandFault(True, reason, t))
        if s.received and not s.tripped:
            desired = np.asarray(self.GetInputPort("hand.desired_state").Eval(context), dtype=float)[: self._n]
            if not np.isfinite(desired).all():
                bad = count_at(np.flatnonzero(~np.isfinite(desired)), "joint", self._names)
                s = self._trip(s, t, f"hand.desired_state is not finite at {bad}; nothing non-finite is sent")
            else:
                beyond = not ((desired >= self._lower).all() and (desired <= self._upper).all())
                if beyond and not s.clipping:
                    _log.warning("hand watchdog at t = %.3f s: hand.desired_state beyond the joint limits at %s; "
                                 "clipped into them", t,
                                 _joints_outside(desired, self._lower, self._upper, 0.0, self._names))
                s = dataclasses.replace(s, clipping=beyond) if beyond != s.clipping else s
        state.get_mutable_abstract_state(self._state_index).set_value(s)

    def _calc_command(self, context, output):
        s = self.watchdog_state(context)
        if s.tripped:
            position = s.hold
        elif s.received:
            desired = np.asarray(self.GetInputPort("hand.desired_state").Eval(context), dtype=float)[: self._n]
            # A non-finite desired state trips at the next update; until then it is held, never sent.
            position = np.clip(desired, self._lower, self._upper) if np.isfinite(desired).all() else self._hold(s)[0]
        else:
            position = self._safe
        message = lcmt_allegro_command()
        message.utime = int(round(context.get_time() * 1e6))
        if position is not None:
            message.num_joints = self._n
            message.joint_position = [float(x) for x in position]
        output.set_value(message)

    def _calc_fault(self, context, output):
        output.set_value(self.watchdog_state(context).fault)
