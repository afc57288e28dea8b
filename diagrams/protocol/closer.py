"""The hand closer of protocol v1 (settle, close until stall, squeeze) as a Drake LeafSystem.

It decides from what a real hand reports, joint state and taxel pressures, so the same
closer runs on the simulated station and on a hand over LCM.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
from pydrake.systems.framework import LeafSystem

from diagrams.station.config import ProtocolConfig
from hand_models import HandSpec


class Phase(enum.IntEnum):
    """The closer's phase, as ``closer.status[0]`` reports it."""

    SETTLE = 0
    CLOSE = 1
    CLOSED = 2


_SETTLE, _CLOSE, _CLOSED = int(Phase.SETTLE), int(Phase.CLOSE), int(Phase.CLOSED)
_SCALARS = ("phase", "start", "close_start", "first_contact", "slow_since", "closed_at")


@dataclasses.dataclass(frozen=True)
class Progress:
    """Where closing stands for the current grasp, read from the closer's discrete state:
    the targets, the targets when closing began, and times in s (``start`` on the context's
    clock, the others since ``start``; NaN until they happen)."""

    phase: Phase
    theta_desired: np.ndarray
    theta_start: np.ndarray
    start: float
    close_start: float
    first_contact: float
    slow_since: float
    closed_at: float


class HandCloser(LeafSystem):
    """Settles the hand at ``hand.preshape``, closes it until it stalls on the object, squeezes.

    Settle (``settle_duration``: joints held at the preshape), close (flexion targets move
    along the hand's closing directions at ``closing_speed`` until every joint has been slower
    than ``stall_speed`` for ``stall_duration`` after the first contact, or
    ``close_max_duration`` has passed), then the targets freeze ``squeeze_offset`` beyond the
    reached angles and the closer reports ``closed``. The first contact is the first update at
    which a taxel presses harder than ``contact_pressure`` or a joint lags its target by more
    than ``contact_tracking_error``; ``contact_results`` and the object's pose, which only a
    simulator has, are never read.

    .. pydrake_system::

        name: HandCloser
        input_ports:
        - hand.preshape
        - hand.state
        - hand.tactile_pressure (optional: without it, contact is tracking error alone)
        output_ports:
        - hand.desired_state
        - closer.status

    ``hand.preshape`` is the 20 joint angles to settle at, latched when the context is
    initialised (``Simulator.Initialize``), which is also when the phases' clock starts.
    `restart` starts it again, for a sequencer that closes the hand several times in one
    simulation (`diagrams.pipeline.verification`).
    ``hand.state`` is [theta, theta_dot] in the hand model's joint order and
    ``hand.tactile_pressure`` the taxel pressures (N/cm^2), read only until the first contact.
    ``hand.desired_state`` is [theta_desired, 0] for the hand's position control.
    ``closer.status`` is [phase (`Phase`), closed_at (s; NaN until closed)].
    """

    def __init__(self, hand: HandSpec, protocol: ProtocolConfig, num_taxels: int):
        super().__init__()
        self._hand, self._protocol = hand, protocol
        n = self._n = len(hand.joint_names)
        # One working vector x, kept as three discrete-state groups: the desired state
        # [theta_desired, 0] (2n) and the status [phase, closed_at on the clock] (2), each
        # exposed as a state output port (no Python per evaluation), then theta_start (n)
        # and the scalars of _SCALARS[1:] (times since start).
        self._desired, self._start_targets = slice(0, n), slice(2 * n + 2, 3 * n + 2)
        self._scalar = {"phase": 2 * n, "closed_at_clock": 2 * n + 1}
        self._scalar.update({name: 3 * n + 2 + k for k, name in enumerate(_SCALARS[1:])})
        self._groups = (slice(0, 2 * n), slice(2 * n, 2 * n + 2), slice(2 * n + 2, 3 * n + 2 + len(_SCALARS) - 1))
        initial = self._initial(hand.open_pose, 0.0)
        self._group_index = [self.DeclareDiscreteState(initial[group]) for group in self._groups]
        self.DeclareVectorInputPort("hand.preshape", n)
        self.DeclareVectorInputPort("hand.state", 2 * n)
        self.DeclareVectorInputPort("hand.tactile_pressure", num_taxels)
        self.DeclareStateOutputPort("hand.desired_state", self._group_index[0])
        self.DeclareStateOutputPort("closer.status", self._group_index[1])
        # Unrestricted updates run before the plant's discrete step at the same time, so the
        # plant steps with the targets decided from the state at that time (not one step late).
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(protocol.control_period, 0.0, self._update)

    def _initial(self, preshape: np.ndarray, start: float) -> np.ndarray:
        x = np.full(self._groups[-1].stop, np.nan)
        x[self._desired] = x[self._start_targets] = preshape
        x[self._n: 2 * self._n] = 0.0
        x[self._scalar["phase"]], x[self._scalar["start"]] = _SETTLE, start
        return x

    def _read(self, context) -> np.ndarray:
        return np.concatenate([context.get_discrete_state(i).get_value() for i in self._group_index])

    def _write(self, state, x: np.ndarray) -> None:
        for index, group in zip(self._group_index, self._groups):
            state.get_mutable_discrete_state(index).SetFromVector(x[group])

    def phase(self, context) -> int:
        """The closer's `Phase` in its own ``context`` (as an int, cheaply)."""
        return int(context.get_discrete_state(self._group_index[1]).get_value()[0])

    def progress(self, context) -> Progress:
        """The closer's state in its own ``context``."""
        x = self._read(context)
        scalars = {name: float(x[self._scalar[name]]) for name in _SCALARS}
        scalars["phase"] = Phase(int(scalars["phase"]))
        return Progress(theta_desired=x[self._desired].copy(), theta_start=x[self._start_targets].copy(), **scalars)

    def _initialize(self, context, state):
        preshape = np.array(self.GetInputPort("hand.preshape").Eval(context), dtype=float)
        self._write(state, self._initial(preshape, context.get_time()))

    def restart(self, context) -> None:
        """Starts again from settle at the current ``hand.preshape``, now, in the closer's
        ``context``, as initialisation does: for a driver that moves the palm while the
        simulation is paused between two steps, so the plant's next step tracks the new preshape."""
        self._initialize(context, context.get_mutable_state())

    def _update(self, context, state):
        if self.phase(context) == _CLOSED:
            return
        x, k = self._read(context), self._scalar
        phase = x[k["phase"]]
        # Time since the start as whole control periods: a restarted closer (`restart`)
        # then decides exactly as one started at t = 0 (where this is the clock itself).
        period = self._protocol.control_period
        t = round((context.get_time() - x[k["start"]]) / period) * period
        if phase == _SETTLE and t >= self._protocol.settle_duration - 1e-9:
            x[k["phase"]], x[k["close_start"]] = _CLOSE, t
            x[self._start_targets] = x[self._desired]
            phase = _CLOSE
        if phase == _CLOSE:
            self._advance_close(context, x, t)
        self._write(state, x)

    def _touching(self, context, theta: np.ndarray, theta_desired: np.ndarray) -> bool:
        cfg = self._protocol
        if np.max(np.abs(theta_desired - theta)) > cfg.contact_tracking_error:
            return True
        pressure_port = self.GetInputPort("hand.tactile_pressure")
        return pressure_port.HasValue(context) and float(np.max(pressure_port.Eval(context))) > cfg.contact_pressure

    def _advance_close(self, context, x: np.ndarray, t: float) -> None:
        """Advances the state vector ``x`` (in place) by one update at ``t`` s since the start."""
        cfg, hand, k = self._protocol, self._hand, self._scalar
        state = self.GetInputPort("hand.state").Eval(context)
        theta, theta_dot = state[: self._n], state[self._n:]
        if np.isnan(x[k["first_contact"]]) and self._touching(context, theta, x[self._desired]):
            x[k["first_contact"]] = t
        if np.all(np.abs(theta_dot) < cfg.stall_speed):
            if np.isnan(x[k["slow_since"]]):
                x[k["slow_since"]] = t
        else:
            x[k["slow_since"]] = np.nan
        first_contact, slow_since = x[k["first_contact"]], x[k["slow_since"]]
        stalled = (not np.isnan(first_contact) and not np.isnan(slow_since)
                   and t - max(first_contact, slow_since) >= cfg.stall_duration - 1e-9)
        if stalled or t - x[k["close_start"]] >= cfg.close_max_duration - 1e-9:
            squeeze = cfg.squeeze_offset * hand.closing_direction
            x[self._desired] = np.clip(theta + squeeze, hand.lower, hand.upper)
            x[k["phase"]], x[k["closed_at"]], x[k["closed_at_clock"]] = _CLOSED, t, t + x[k["start"]]
            return
        ramp = cfg.closing_speed * (t - x[k["close_start"]]) * hand.closing_direction
        x[self._desired] = np.clip(x[self._start_targets] + ramp, hand.lower, hand.upper)
