"""The hand-driver watchdog of a hand over LCM: it turns the desired state into the joint
command, and holds the hand still when its status stops arriving."""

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


def check_status_joints(status: lcmt_allegro_status, num_joints: int, channel: str) -> bool:
    """True where ``status`` is a hand's status (``num_joints`` > 0), False for the empty
    message a subscriber holds before any has arrived; a ValueError naming the channel where
    it has the wrong number of joints or arrays that disagree with it."""
    if status.num_joints == 0:
        return False
    if status.num_joints != num_joints:
        raise ValueError(f"lcmt_allegro_status on {channel}: num_joints is {status.num_joints}, the hand "
                         f"has {num_joints} joints")
    for field in ("joint_position_measured", "joint_velocity_estimated"):
        if len(getattr(status, field)) != num_joints:
            raise ValueError(f"lcmt_allegro_status on {channel}: {field} has {len(getattr(status, field))} "
                             f"entries, num_joints is {num_joints}")
    return True


@dataclasses.dataclass(frozen=True)
class WatchdogState:
    """The watchdog's abstract state (times in s of the diagram's clock).

    ``start``: the time of its first update (NaN before); ``received``: whether any status has
    arrived; ``last_utime``/``last_change``: the newest status's utime and when it was seen;
    ``measured``: that status's joint positions; ``hold``: the positions commanded while
    tripped (None while not); ``fault``: what ``hand.fault`` reports."""

    start: float = math.nan
    received: bool = False
    last_utime: int = 0
    last_change: float = math.nan
    measured: np.ndarray | None = None
    hold: np.ndarray | None = None
    fault: HandFault = NO_FAULT

    @property
    def tripped(self) -> bool:
        return self.hold is not None


class HandWatchdog(LeafSystem):
    """Sends ``hand.desired_state``'s positions as the hand's command while the hand's status
    keeps coming; holds the hand when it stops.

    .. pydrake_system::

        name: HandWatchdog
        input_ports:
        - hand.desired_state
        - hand.status
        output_ports:
        - hand.command
        - hand.fault

    ``hand.desired_state`` is [theta_desired (n), theta_dot_desired (n)] in the hand model's
    joint order (velocities are not sent); ``hand.status`` the newest ``lcmt_allegro_status``
    (an LcmSubscriberSystem's output: the empty message until one has arrived).
    ``hand.command`` is the ``lcmt_allegro_command`` to publish (utime: the diagram time in
    us; positions only, ``num_torques`` = 0). ``hand.fault`` is a `HandFault`.

    Every ``period`` s (a periodic unrestricted update) the watchdog notes whether the status's
    utime has changed. Where it has not for longer than ``timeout`` s of diagram time, the
    watchdog trips: from then on the command holds the joint positions of the last status
    received (latched at the trip), or ``safe_position`` where one is given, whatever the
    desired state, and ``hand.fault`` says why. A trip is latched: it holds even when status
    comes back, until ``Reset`` (or a fresh context), because a hand that lost its link may
    be anywhere and the desired state may be stale; a person decides when to go on.

    Before any status has arrived the command is empty (``num_joints`` = 0, which a hand
    ignores), or ``safe_position`` where one is given; once ``timeout`` s have passed without
    one, ``hand.fault`` is active ("no status ever received"), not latched: there is nothing
    to hold, and the first status clears it. Each fault is logged once at WARNING.
    """

    def __init__(self, num_joints: int, period: float, timeout: float, safe_position=(),
                 channel: str = "status"):
        super().__init__()
        if not period > 0 or not timeout > 0:
            raise ValueError(f"HandWatchdog: period ({period}) and timeout ({timeout}) must be positive")
        safe = np.asarray(safe_position, dtype=float).reshape(-1)
        if safe.size not in (0, num_joints):
            raise ValueError(f"HandWatchdog: safe_position has {safe.size} angles, the hand has {num_joints} joints")
        self._n, self._timeout, self._channel = num_joints, timeout, channel
        self._safe = safe.copy() if safe.size else None
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(WatchdogState()))
        self.DeclareVectorInputPort("hand.desired_state", 2 * num_joints)
        self.DeclareAbstractInputPort("hand.status", AbstractValue.Make(lcmt_allegro_status()))
        state = self.abstract_state_ticket(self._state_index)
        self.DeclareAbstractOutputPort(
            "hand.command", lambda: AbstractValue.Make(lcmt_allegro_command()), self._calc_command,
            {state, self.input_port_ticket(self.GetInputPort("hand.desired_state").get_index()), self.time_ticket()})
        self.DeclareAbstractOutputPort("hand.fault", lambda: AbstractValue.Make(NO_FAULT), self._calc_fault, {state})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def watchdog_state(self, context) -> WatchdogState:
        """The state in the watchdog's own ``context``."""
        return context.get_abstract_state(self._state_index).get_value()

    def Reset(self, root_context) -> None:
        """Clears a trip (and everything seen) in the diagram context ``root_context``: the
        next status arms the watchdog again."""
        self.GetMyMutableContextFromRoot(root_context).get_mutable_abstract_state(
            self._state_index).set_value(WatchdogState())

    def _update(self, context, state):
        s = self.watchdog_state(context)
        t = context.get_time()
        s = dataclasses.replace(s, start=t) if math.isnan(s.start) else s
        status = self.GetInputPort("hand.status").Eval(context)
        fresh = check_status_joints(status, self._n, self._channel) and (
            not s.received or status.utime != s.last_utime)
        if fresh:
            measured = np.array(status.joint_position_measured, dtype=float)
            if not s.received and s.fault.active:
                _log.info("hand watchdog: first status on %s at t = %.3f s; fault cleared", self._channel, t)
            s = dataclasses.replace(s, received=True, last_utime=status.utime, last_change=t, measured=measured,
                                    fault=s.fault if s.tripped else NO_FAULT)
        elif not s.tripped:
            waited = t - (s.last_change if s.received else s.start)
            if waited > self._timeout and not s.fault.active:
                if s.received:
                    reason = (f"no status on {self._channel} for {waited:.3f} s (timeout {self._timeout:g} s); "
                              f"holding the {'safe' if self._safe is not None else 'last measured'} position")
                    hold = (self._safe if self._safe is not None else s.measured).copy()
                else:
                    reason = (f"no status ever received on {self._channel} in {waited:.3f} s "
                              f"(timeout {self._timeout:g} s)")
                    hold = None
                _log.warning("hand watchdog %s at t = %.3f s: %s", "tripped" if hold is not None else "fault",
                             t, reason)
                s = dataclasses.replace(s, hold=hold, fault=HandFault(True, reason, t))
        state.get_mutable_abstract_state(self._state_index).set_value(s)

    def _calc_command(self, context, output):
        s = self.watchdog_state(context)
        if s.tripped:
            position = s.hold
        elif s.received:
            position = np.asarray(self.GetInputPort("hand.desired_state").Eval(context))[: self._n]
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
