"""The hardware station's watchdog against bad input: a status that is malformed, not finite or
beyond the joint limits, a tactile message that is malformed or not finite, a desired state
that is not finite or beyond the limits, and the hand-sim's checks of its duration and LCM
URL. All over Drake's LCM (memq://) with the real hardware station and hand-sim, as in
test_hardware.py."""

import dataclasses
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_allegro_command, lcmt_allegro_status
from pydrake.lcm import DrakeLcm, DrakeLcmParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem, LcmSubscriberSystem

from diagrams.station.config import LcmHandDriver, StationConfig
from diagrams.station.hand_sim import MakeHandSim, run_hand_sim
from diagrams.station.hardware import MakeHandHardwareInterface, lcm_url_problem, rest_position
from diagrams.station.lcmtypes.palmgrasp_lcm import lcmt_palmhand_tactile
from diagrams.station.station import MakeGraspStation
from hand_models.tactile_layout import TactileLayout

REPO = Path(__file__).resolve().parents[3]
DRIVER = LcmHandDriver()
PERIOD, TIMEOUT = DRIVER.command_period, DRIVER.status_timeout


def lcm_config(url="memq://", **driver):
    return StationConfig(hand_driver=dataclasses.replace(DRIVER, **driver),
                         lcm_buses={"default": DrakeLcmParams(lcm_url=url)})


def status_message(t, theta, velocity=None, num_joints=None):
    theta = np.asarray(theta, dtype=float)
    n = len(theta)
    status = lcmt_allegro_status()
    status.utime = int(round(t * 1e6))
    status.num_joints = n if num_joints is None else num_joints
    status.joint_position_measured = theta.tolist()
    status.joint_velocity_estimated = (np.zeros(n) if velocity is None else np.asarray(velocity)).tolist()
    status.joint_position_commanded = theta.tolist()
    status.joint_torque_commanded = [0.0] * n
    return status


class ScriptedHand(LeafSystem):
    """Publishes ``script(t)`` (an lcmt_allegro_status, or None for silence) and
    ``tactile(t)`` (an lcmt_palmhand_tactile, or None) every status period on ``lcm``."""

    def __init__(self, lcm, script, tactile=lambda t: None):
        super().__init__()
        self._lcm, self._script, self._tactile = lcm, script, tactile
        self.DeclarePeriodicPublishEvent(DRIVER.status_period, 0.0, self._publish)

    def _publish(self, context):
        t = context.get_time()
        for channel, message in ((DRIVER.status_channel, self._script(t)), (DRIVER.tactile_channel, self._tactile(t))):
            if message is not None:
                self._lcm.Publish(channel, message.encode(), t)


class Rig:
    """The hardware station on a memq:// bus with a ScriptedHand, the desired state as a fixed
    input, and a listener of the commands it publishes."""

    def __init__(self, hand, script, desired, config=None, tactile=lambda t: None):
        config = lcm_config() if config is None else config
        builder = DiagramBuilder()
        bus = DrakeLcm("memq://")
        lcm = builder.AddSystem(LcmInterfaceSystem(bus))
        self.station = builder.AddSystem(MakeHandHardwareInterface(config, hand, lcm=lcm))
        builder.ExportInput(self.station.GetInputPort("hand.desired_state"), "desired")
        self.listener = builder.AddSystem(LcmSubscriberSystem.Make(DRIVER.command_channel, lcmt_allegro_command, lcm))
        builder.AddSystem(ScriptedHand(bus, script, tactile))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.set_desired(desired)
        self.commands = []  # every command published, as (t, positions)

    def set_desired(self, desired):
        self.diagram.get_input_port().FixValue(self.context, np.asarray(desired, dtype=float))

    def advance(self, until):
        """Advances in command periods, recording each command the listener has received."""
        while self.context.get_time() < until - 1e-9:
            self.simulator.AdvanceTo(min(until, self.context.get_time() + PERIOD))
            command = self.command()
            self.commands.append((self.context.get_time(), np.asarray(command.joint_position, dtype=float)))

    def command(self):
        return self.listener.get_output_port().Eval(self.listener.GetMyContextFromRoot(self.context))

    def fault(self):
        return self.station.GetOutputPort("hand.fault").Eval(self.station.GetMyContextFromRoot(self.context))

    def output(self, name):
        return self.station.GetOutputPort(name).Eval(self.station.GetMyContextFromRoot(self.context))

    def state(self):
        return self.station.GetOutputPort("hand.state").Eval(self.station.GetMyContextFromRoot(self.context))

    def assert_every_command_finite_and_within(self, hand):
        for t, position in self.commands:
            assert np.isfinite(position).all(), f"a non-finite command at t = {t:.3f} s: {position}"
            if position.size:
                assert (position >= hand.lower).all() and (position <= hand.upper).all(), t


def desired_at(hand, theta):
    return np.concatenate([theta, np.zeros(hand.num_joints)])


def nan_at(theta, joint=3):
    theta = np.array(theta, dtype=float)
    theta[joint] = np.nan
    return theta


def test_a_nan_status_is_a_fault_and_never_reaches_hand_state(hand, caplog):
    """Good status until 0.1 s, NaN positions from then on until 0.2 s, then silence: the NaN
    status trips the watchdog at once (not the timeout), hand.state keeps the last good status,
    and the command holds that finite position through the silence that follows."""
    good = hand.open_pose + 0.01 * hand.closing_direction

    def script(t):
        if t < 0.1 - 1e-9:
            return status_message(t, good)
        if t < 0.2 - 1e-9:
            return status_message(t, nan_at(good))
        return None

    desired = desired_at(hand, np.clip(hand.open_pose + 0.3 * hand.closing_direction, hand.lower, hand.upper))
    rig = Rig(hand, script, desired)
    with caplog.at_level(logging.WARNING, logger="diagrams.systems.hand_watchdog"):
        rig.advance(0.09)
        assert not rig.fault().active
        assert np.allclose(rig.command().joint_position, desired[:20])
        rig.advance(0.1 + 3 * PERIOD)
        fault = rig.fault()
        assert fault.active and "joint_position_measured is not finite at 1 joint(s) (thumb_ip)" in fault.reason
        assert "holding the last measured position" in fault.reason
        assert 0.1 <= fault.since <= 0.1 + 2 * PERIOD + 1e-9  # at once, not after the 0.1 s timeout
        assert np.array_equal(rig.state()[:20], good) and np.isfinite(rig.state()).all()
        rig.advance(0.2 + 3 * TIMEOUT)  # status stops: still the same latched trip, holding finite angles
    assert rig.fault() == fault
    assert np.allclose(rig.command().joint_position, good)
    assert np.array_equal(rig.state()[:20], good)
    rig.assert_every_command_finite_and_within(hand)
    assert [r.levelno for r in caplog.records].count(logging.WARNING) == 1


def test_a_nan_first_status_holds_the_rest_pose(hand):
    """The very first status is NaN: nothing finite was ever measured, so the trip holds the
    documented rest pose (the open pose clipped into the limits); hand.state stays zeros."""
    rig = Rig(hand, lambda t: status_message(t, np.full(20, np.nan)), desired_at(hand, hand.open_pose))
    rig.advance(0.05)
    fault = rig.fault()
    assert fault.active and "not finite at 20 joint(s)" in fault.reason and "holding the rest position" in fault.reason
    command = rig.command()
    assert command.num_joints == 20 and np.array_equal(command.joint_position, rest_position(hand))
    assert np.isfinite(rest_position(hand)).all() and not hand.check_theta(rest_position(hand), tol=0.0)
    assert np.array_equal(rig.state(), np.zeros(40))
    rig.assert_every_command_finite_and_within(hand)


def test_a_nan_velocity_is_a_fault(hand):
    velocity = np.zeros(20)
    velocity[0] = np.inf
    rig = Rig(hand, lambda t: status_message(t, hand.open_pose, velocity), desired_at(hand, hand.open_pose))
    rig.advance(0.02)
    assert rig.fault().active and "joint_velocity_estimated is not finite" in rig.fault().reason
    assert np.isfinite(rig.state()).all()


def test_a_status_beyond_the_joint_limits_is_a_fault(hand):
    """A measured angle 1 rad beyond a limit (a broken encoder): a fault; a hand a little
    beyond a limit (within the tolerance, as a PD hand pressing on its stop is) is not."""
    beyond = hand.open_pose.copy()
    beyond[5] = hand.upper[5] + 1.0
    good = hand.open_pose + 0.02 * hand.closing_direction
    rig = Rig(hand, lambda t: status_message(t, good if t < 0.05 - 1e-9 else beyond), desired_at(hand, hand.open_pose))
    rig.advance(0.04)
    assert not rig.fault().active
    rig.advance(0.05 + 5 * PERIOD)  # the trip, then its command reaches the listener
    fault = rig.fault()
    assert fault.active and f"beyond the joint limits at {hand.joint_names[5]} {beyond[5]:.3f}" in fault.reason
    assert np.allclose(rig.command().joint_position, good) and np.array_equal(rig.state()[:20], good)

    slightly = hand.open_pose.copy()
    slightly[5] = hand.upper[5] + 0.01
    rig = Rig(hand, lambda t: status_message(t, slightly), desired_at(hand, hand.open_pose))
    rig.advance(0.05)
    assert not rig.fault().active and np.array_equal(rig.state()[:20], slightly)


def test_a_status_with_19_joints_is_a_fault_not_an_exception(hand):
    """Before: ValueError inside AdvanceTo, the station dead. Now: a fault, the rest pose held."""
    rig = Rig(hand, lambda t: status_message(t, np.zeros(19)), desired_at(hand, hand.open_pose))
    rig.advance(0.05)  # no exception
    fault = rig.fault()
    assert fault.active and "lcmt_allegro_status on PALMHAND_STATUS: num_joints is 19, the hand has 20" in fault.reason
    assert np.array_equal(rig.state(), np.zeros(40))
    assert np.array_equal(rig.command().joint_position, rest_position(hand))



def tactile_message(hand, pressure, wrench=()):
    message = lcmt_palmhand_tactile()
    message.num_taxels, message.pressure = len(pressure), [float(p) for p in pressure]
    message.num_links, message.wrench = len(wrench), [list(map(float, row)) for row in wrench]
    return message


@pytest.mark.parametrize("bad, says", [
    ("nan pressure", "pressure is not finite at 1 taxel(s) (7)"),
    ("inf wrench", "wrench is not finite at 1 link(s) (2)"),
    ("5 wrenches", "5 link wrenches (5 rows), expected 0 or 16 (the tactile links) of 6 values"),
])
def test_a_bad_tactile_message_is_a_fault_and_never_reaches_the_tactile_outputs(hand, caplog, bad, says):
    """Good status throughout; a good tactile message until 0.05 s, then a bad one: the
    watchdog trips naming it and holds the last measured pose, and the tactile outputs keep
    the good message's reading."""
    T, L = TactileLayout.from_hand(hand).num_taxels, len(hand.tactile_links)
    good = tactile_message(hand, np.arange(T) * 0.01, np.ones((L, 6)))
    pressure, wrench = np.arange(T) * 0.01, np.ones((L, 6))
    if bad == "nan pressure":
        pressure[7] = np.nan
    elif bad == "inf wrench":
        wrench[2, 4] = np.inf
    else:
        wrench = wrench[:5]
    broken = tactile_message(hand, pressure, wrench)
    theta = hand.open_pose
    rig = Rig(hand, lambda t: status_message(t, theta), desired_at(hand, theta),
              tactile=lambda t: good if t < 0.05 else broken)
    with caplog.at_level(logging.WARNING):
        rig.advance(0.03)
        assert not rig.fault().active
        assert np.array_equal(rig.output("hand.tactile_pressure"), np.float32(good.pressure))
        rig.advance(0.1)
    fault = rig.fault()
    assert fault.active and f"bad tactile: lcmt_palmhand_tactile on {DRIVER.tactile_channel}: {says}" in fault.reason
    assert fault.reason.endswith("holding the last measured position") and 0.05 <= fault.since < 0.06
    assert np.array_equal(rig.output("hand.tactile_pressure"), np.float32(good.pressure))
    assert np.array_equal(rig.output("hand.contact_wrenches"), np.ones(6 * L))
    assert np.allclose(rig.commands[-1][1], np.clip(theta, hand.lower, hand.upper))
    rig.assert_every_command_finite_and_within(hand)
    assert "bad tactile" in caplog.text


def test_a_nan_desired_state_is_never_sent(hand, caplog):
    """The desired state turns NaN at 0.05 s: no command carries it (not even the one
    published before the watchdog's next update); the watchdog trips, holding the last
    measured position, latched until Reset."""
    measured = hand.open_pose + 0.01 * hand.closing_direction
    rig = Rig(hand, lambda t: status_message(t, measured), desired_at(hand, hand.open_pose))
    rig.advance(0.05)
    assert not rig.fault().active
    rig.set_desired(desired_at(hand, nan_at(hand.open_pose, joint=7)))
    with caplog.at_level(logging.WARNING, logger="diagrams.systems.hand_watchdog"):
        rig.advance(0.1)
    fault = rig.fault()
    assert fault.active and f"hand.desired_state is not finite at 1 joint(s) ({hand.joint_names[7]})" in fault.reason
    assert "holding the last measured position" in fault.reason
    assert np.allclose(rig.command().joint_position, measured)
    rig.assert_every_command_finite_and_within(hand)
    rig.set_desired(desired_at(hand, hand.open_pose))  # good again: the trip holds until Reset
    rig.advance(0.15)
    assert rig.fault() == fault and np.allclose(rig.command().joint_position, measured)
    rig.station.GetSubsystemByName("watchdog").Reset(rig.context)
    rig.advance(0.2)
    assert not rig.fault().active and np.allclose(rig.command().joint_position, hand.open_pose)


def test_a_desired_state_beyond_the_limits_is_clipped(hand, caplog):
    """1 rad beyond the limits: clipped into them (not a fault), logged once."""
    beyond = hand.open_pose.copy()
    beyond[:4] = hand.upper[:4] + 1.0
    beyond[8] = hand.lower[8] - 1.0
    rig = Rig(hand, lambda t: status_message(t, hand.open_pose), desired_at(hand, beyond))
    with caplog.at_level(logging.WARNING, logger="diagrams.systems.hand_watchdog"):
        rig.advance(0.1)
    assert not rig.fault().active
    sent = np.asarray(rig.command().joint_position)
    assert np.array_equal(sent, np.clip(beyond, hand.lower, hand.upper))
    assert sent[0] == hand.upper[0] and sent[8] == hand.lower[8]
    rig.assert_every_command_finite_and_within(hand)
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "beyond the joint limits at thumb_cmc_abd" in warnings[0]


def test_the_hand_sim_stays_finite_when_the_controller_goes_nan(hand, can):
    """The hand-sim and the hardware station in one process: a NaN desired state at 0.05 s
    (before: forwarded, the plant's state NaN). Now the plant stays finite and still, and a NaN
    command published straight at the hand-sim is ignored as well."""
    config = lcm_config()
    builder = DiagramBuilder()
    bus = DrakeLcm("memq://")
    lcm = builder.AddSystem(LcmInterfaceSystem(bus))
    sim = builder.AddSystem(MakeHandSim(config, hand, can, lcm=lcm))
    station = builder.AddSystem(MakeHandHardwareInterface(config, hand, lcm=lcm))
    builder.ExportInput(station.GetInputPort("hand.desired_state"), "desired")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    port = diagram.get_input_port()
    port.FixValue(context, desired_at(hand, hand.open_pose))
    simulator.AdvanceTo(0.05)
    port.FixValue(context, desired_at(hand, np.full(20, np.nan)))
    simulator.AdvanceTo(0.15)
    plant_state = sim.GetOutputPort("hand.state").Eval(sim.GetMyContextFromRoot(context))
    assert np.isfinite(plant_state).all() and np.abs(plant_state[:20] - hand.open_pose).max() < 0.01
    assert station.GetOutputPort("hand.fault").Eval(station.GetMyContextFromRoot(context)).active

    command = lcmt_allegro_command()  # straight at the hand-sim, past any watchdog
    command.num_joints, command.joint_position = 20, [float("nan")] * 20
    bus.Publish(DRIVER.command_channel, command.encode(), context.get_time())
    simulator.AdvanceTo(0.2)
    receiver = sim.GetSubsystemByName("command_receiver")
    assert np.isfinite(receiver.get_output_port().Eval(receiver.GetMyContextFromRoot(context))).all()
    assert np.isfinite(sim.GetOutputPort("hand.state").Eval(sim.GetMyContextFromRoot(context))).all()


def test_the_hand_sim_clips_a_command_into_the_limits_and_ignores_one_of_the_wrong_size(hand, can, caplog):
    """Commands published straight at the hand-sim, as a client without the watchdog would:
    one beyond the limits is taken clipped into them; one with 19 joints is ignored (logged,
    the hand keeps the last good command), not an exception that would end the hand-sim."""
    builder = DiagramBuilder()
    bus = DrakeLcm("memq://")
    lcm = builder.AddSystem(LcmInterfaceSystem(bus))
    sim = builder.AddSystem(MakeHandSim(lcm_config(), hand, can, lcm=lcm))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    receiver = sim.GetSubsystemByName("command_receiver")

    def desired():
        return receiver.get_output_port().Eval(receiver.GetMyContextFromRoot(context))[:20]

    beyond = hand.open_pose.copy()
    beyond[0], beyond[8] = hand.upper[0] + 0.5, hand.lower[8] - 0.5
    command = lcmt_allegro_command()
    command.num_joints, command.joint_position = 20, beyond.tolist()
    bus.Publish(DRIVER.command_channel, command.encode(), 0.0)
    simulator.AdvanceTo(0.02)
    assert np.array_equal(desired(), np.clip(beyond, hand.lower, hand.upper))
    command.num_joints, command.joint_position = 19, [0.0] * 19
    with caplog.at_level(logging.WARNING):
        bus.Publish(DRIVER.command_channel, command.encode(), context.get_time())
        simulator.AdvanceTo(0.04)
    assert np.array_equal(desired(), np.clip(beyond, hand.lower, hand.upper))
    assert f"ignored a command on {DRIVER.command_channel} with num_joints 19 with 19 positions" in caplog.text


@pytest.mark.parametrize("duration", [-1.0, float("nan"), 0.0])
def test_hand_sim_refuses_a_bad_duration(duration):
    with pytest.raises(ValueError, match=r"^--duration (-1|nan|0): must be a positive number of simulated seconds"):
        run_hand_sim(duration=duration, lcm_url="memq://")


def test_hand_sim_refuses_an_lcm_url_that_does_not_open(hand):
    assert lcm_url_problem("memq://") is None and lcm_url_problem("udpm://239.255.76.67:7667?ttl=0") is None
    with pytest.raises(ValueError, match=r"^--lcm 'bogus://x': liblcm cannot open it \(LCM provider \"bogus\""):
        run_hand_sim(lcm_url="bogus://x", duration=1.0)
    with pytest.raises(ValueError, match=r"Bad multicast IP address"):
        run_hand_sim(lcm_url="udpm://999.1.1.1:7667", duration=1.0)
    with pytest.raises(ValueError, match=r"^lcm_buses.default.lcm_url 'bogus://x': liblcm cannot open it"):
        run_hand_sim(config=lcm_config("bogus://x"), duration=1.0)
    with pytest.raises(ValueError, match=r"lcm_buses.default.lcm_url 'bogus://x'"):  # the hardware station too
        MakeGraspStation(lcm_config("bogus://x"), hand, hardware=True)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("argv, says", [(["--duration", "-1"], "--duration -1: must be a positive number"),
                                        (["--duration", "nan"], "--duration nan: must be a positive number"),
                                        (["--lcm", "bogus://x", "--duration", "1"],
                                         "--lcm 'bogus://x': liblcm cannot open it")])
def test_the_command_line_says_one_line_and_exits_2(argv, says):
    """Before: rc 0 after simulating nothing, or "250 status messages" on a bus that never opened."""
    result = subprocess.run([sys.executable, "-m", "diagrams.cli", "hand-sim", *argv], cwd=REPO,
                            capture_output=True, text=True, timeout=110)
    assert result.returncode == 2, result
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("palmgrasp hand-sim: error: ") and says in lines[0], result
    assert "status messages" not in result.stdout
