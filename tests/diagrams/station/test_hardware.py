"""The station's hardware mode (a hand over LCM), its watchdog, and the simulated hand that
speaks the same messages (``palmgrasp hand-sim``)."""

import dataclasses
import logging
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_allegro_command, lcmt_allegro_status
from pydrake.lcm import DrakeLcm, DrakeLcmParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem, LcmSubscriberSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from diagrams.protocol.rollout import RolloutRunner
from diagrams.station.config import LcmHandDriver, StationConfig
from diagrams.station.hand_sim import MakeHandSim
from diagrams.station.hardware import MakeHandHardwareInterface
from diagrams.station.lcmtypes.palmgrasp_lcm import lcmt_palmhand_tactile
from diagrams.station.station import MakeGraspStation
from diagrams.systems.hand_watchdog import HandFault
from hand_models import grasp_to_rigid_transform
from hand_models.tactile_layout import TactileLayout

REPO = Path(__file__).resolve().parents[3]
DRIVER = LcmHandDriver()  # protocol v1 defaults: 4 ms command and status periods, 0.1 s timeout
PERIOD, TIMEOUT = DRIVER.command_period, DRIVER.status_timeout


def lcm_config(url="memq://", **driver):
    return StationConfig(hand_driver=dataclasses.replace(DRIVER, **driver),
                         lcm_buses={"default": DrakeLcmParams(lcm_url=url)})


class FakeHand(LeafSystem):
    """Publishes a status every 4 ms on ``lcm`` while ``active(t)``: positions
    ``theta0 + 0.05 sin(2 pi t)``, so the last one before a stop is known (``last``)."""

    def __init__(self, lcm, theta0, active, channel=DRIVER.status_channel):
        super().__init__()
        self._lcm, self._theta0, self._active, self._channel = lcm, np.asarray(theta0), active, channel
        self._n = len(theta0)
        self.last = None
        self.DeclarePeriodicPublishEvent(DRIVER.status_period, 0.0, self._publish)

    def _publish(self, context):
        t = context.get_time()
        if not self._active(t):
            return
        theta = self._theta0 + 0.05 * np.sin(2 * np.pi * t)
        status = lcmt_allegro_status()
        status.utime, status.num_joints = int(round(t * 1e6)), self._n
        status.joint_position_measured = theta.tolist()
        status.joint_velocity_estimated = [0.0] * self._n
        status.joint_position_commanded = theta.tolist()
        status.joint_torque_commanded = [0.0] * self._n
        self._lcm.Publish(self._channel, status.encode(), t)
        self.last = theta


def hardware_rig(hand, desired, config=None, fake_hand_active=None):
    """The hardware station on a shared memq:// bus with a constant desired state, a command
    listener and optionally a FakeHand; returns (diagram, station, listener, fake hand)."""
    config = lcm_config() if config is None else config
    builder = DiagramBuilder()
    bus = DrakeLcm("memq://")  # published on directly by FakeHand; pumped by the diagram's LcmInterfaceSystem
    lcm = builder.AddSystem(LcmInterfaceSystem(bus))
    station = builder.AddSystem(MakeHandHardwareInterface(config, hand, lcm=lcm))
    source = builder.AddSystem(ConstantVectorSource(desired))
    builder.Connect(source.get_output_port(), station.GetInputPort("hand.desired_state"))
    listener = builder.AddSystem(LcmSubscriberSystem.Make(config.hand_driver.command_channel,
                                                          lcmt_allegro_command, lcm))
    fake = None
    if fake_hand_active is not None:
        fake = builder.AddSystem(FakeHand(bus, hand.open_pose, fake_hand_active))
    return builder.Build(), station, listener, fake


def closing_target(hand, theta, amount):
    return np.concatenate([np.clip(theta + amount * hand.closing_direction, hand.lower, hand.upper),
                           np.zeros(hand.num_joints)])


def test_hardware_station_has_the_simulation_hand_ports(hand, can):
    hardware = MakeGraspStation(lcm_config(), hand, hardware=True)
    simulation = MakeGraspStation(StationConfig(), hand, can)
    assert hardware.get_name() == "GraspStation"
    assert hardware.num_input_ports() == 1 and hardware.get_input_port(0).get_name() == "hand.desired_state"
    assert hardware.get_input_port(0).size() == simulation.GetInputPort("hand.desired_state").size() == 40
    sizes = {"hand.state": 40, "hand.tactile_pressure": TactileLayout.from_hand(hand).num_taxels,
             "hand.contact_wrenches": 96, "hand.tactile": 0}
    for name, size in sizes.items():
        assert hardware.GetOutputPort(name).size() == simulation.GetOutputPort(name).size() == size, name
    assert hardware.HasOutputPort("hand.fault") and not simulation.HasOutputPort("hand.fault")
    assert not hardware.HasOutputPort("object.pose")


def test_a_simulated_driver_is_no_hardware(hand):
    with pytest.raises(ValueError, match="LcmHandDriver"):
        MakeHandHardwareInterface(StationConfig(), hand)


def test_a_port_of_the_wrong_size_is_named(hand):
    builder = DiagramBuilder()
    station = builder.AddSystem(MakeHandHardwareInterface(lcm_config(), hand))
    source = builder.AddSystem(ConstantVectorSource(np.zeros(hand.num_joints)))
    with pytest.raises(RuntimeError, match=r"hand\.desired_state of System GraspStation \(size 40\)"):
        builder.Connect(source.get_output_port(), station.GetInputPort("hand.desired_state"))


@pytest.mark.timeout(30)
def test_watchdog_faults_when_no_hand_answers(hand, caplog):
    """No hand on the bus: the command stays empty and the fault comes within the timeout plus
    one period, logged once."""
    diagram, station, listener, _ = hardware_rig(hand, closing_target(hand, hand.open_pose, 0.3))
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    fault_port, station_context = station.GetOutputPort("hand.fault"), station.GetMyContextFromRoot(context)
    start = time.monotonic()
    with caplog.at_level(logging.WARNING, logger="diagrams.systems.hand_watchdog"):
        tripped = None
        while context.get_time() < 3 * TIMEOUT:
            simulator.AdvanceTo(context.get_time() + PERIOD)
            assert listener.get_output_port().Eval(listener.GetMyContextFromRoot(context)).num_joints == 0
            fault = fault_port.Eval(station_context)
            tripped = context.get_time() if tripped is None and fault.active else tripped
    assert time.monotonic() - start < 5.0
    assert fault.active and "no status ever received on PALMHAND_STATUS" in fault.reason
    print(f"\nwatchdog, no hand: fault at t = {fault.since:.3f} s (timeout {TIMEOUT} s, period {PERIOD} s)")
    assert TIMEOUT < fault.since <= TIMEOUT + PERIOD + 1e-9 and tripped <= TIMEOUT + 2 * PERIOD + 1e-9
    assert len([r for r in caplog.records if r.levelno == logging.WARNING]) == 1
    assert np.allclose(station.GetOutputPort("hand.state").Eval(station_context), 0.0)


def test_watchdog_holds_the_last_measured_position_when_status_stops(hand, caplog):
    """Status until 0.2 s, again from 0.5 s: the command follows the desired state, then after
    the timeout holds the last measured position; the trip is latched until Reset."""
    desired = closing_target(hand, hand.open_pose, 0.3)
    stop, resume = 0.2, 0.5
    diagram, station, listener, fake = hardware_rig(hand, desired,
                                                    fake_hand_active=lambda t: t < stop - 1e-9 or t >= resume)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station_context = station.GetMyContextFromRoot(context)

    def command():
        return listener.get_output_port().Eval(listener.GetMyContextFromRoot(context))

    simulator.AdvanceTo(stop - 0.02)
    assert command().num_joints == 20 and np.allclose(command().joint_position, desired[:20])
    assert not station.GetOutputPort("hand.fault").Eval(station_context).active
    state = station.GetOutputPort("hand.state").Eval(station_context)  # the newest status, or the one before
    assert any(np.allclose(state[:20], hand.open_pose + 0.05 * np.sin(2 * np.pi * (context.get_time() - lag)),
                           atol=1e-12) for lag in (0.0, DRIVER.status_period))
    with caplog.at_level(logging.WARNING, logger="diagrams.systems.hand_watchdog"):
        simulator.AdvanceTo(stop)
        last = fake.last.copy()
        simulator.AdvanceTo(stop + TIMEOUT + 3 * PERIOD)
    fault = station.GetOutputPort("hand.fault").Eval(station_context)
    assert fault.active and "no status on PALMHAND_STATUS for" in fault.reason and "last measured" in fault.reason
    last_status = stop - DRIVER.status_period
    print(f"\nwatchdog, status stopped (last at t = {last_status:.3f} s): tripped at t = {fault.since:.3f} s, "
          f"{fault.since - last_status:.3f} s after the last status (timeout {TIMEOUT} s); reason: {fault.reason}")
    assert TIMEOUT < fault.since - last_status <= TIMEOUT + 2 * PERIOD + 1e-9
    assert [r.levelno for r in caplog.records].count(logging.WARNING) == 1
    assert np.allclose(command().joint_position, last)
    simulator.AdvanceTo(resume + 0.05)  # status is back: the trip holds
    held = station.GetOutputPort("hand.fault").Eval(station_context)
    assert (held.active, held.reason, held.since) == (True, fault.reason, fault.since)
    assert np.allclose(command().joint_position, last)
    station.GetSubsystemByName("watchdog").Reset(context)
    simulator.AdvanceTo(resume + 0.07)
    cleared = station.GetOutputPort("hand.fault").Eval(station_context)
    assert isinstance(cleared, HandFault) and not cleared.active and cleared.reason == ""
    assert np.allclose(command().joint_position, desired[:20])


def test_watchdog_sends_the_safe_position(hand):
    safe = np.clip(hand.open_pose + 0.01, hand.lower, hand.upper)
    diagram, station, listener, _ = hardware_rig(
        hand, closing_target(hand, hand.open_pose, 0.3), lcm_config(safe_position=safe.tolist()))
    simulator = Simulator(diagram)
    simulator.AdvanceTo(2 * TIMEOUT)
    command = listener.get_output_port().Eval(listener.GetMyContextFromRoot(simulator.get_context()))
    assert command.num_joints == 20 and np.allclose(command.joint_position, safe)
    with pytest.raises(ValueError, match="safe_position has 3 angles"):
        MakeHandHardwareInterface(lcm_config(safe_position=[0.0, 0.0, 0.0]), hand)
    beyond = hand.open_pose.copy()
    beyond[5] = hand.upper[5] + 0.1
    with pytest.raises(ValueError, match=f"safe_position: outside the joint limits at {hand.joint_names[5]}"):
        MakeHandHardwareInterface(lcm_config(safe_position=beyond.tolist()), hand)


def test_a_malformed_status_or_tactile_message_is_a_fault_not_an_error(hand):
    """A status with 19 joints is the watchdog's fault (the station goes on, hand.state stays
    zeros; more cases in test_hardware_faults.py); so is a tactile message with 400 taxels:
    the tactile outputs stay zeros and say why."""
    builder = DiagramBuilder()
    bus = DrakeLcm("memq://")
    lcm = builder.AddSystem(LcmInterfaceSystem(bus))
    station = builder.AddSystem(MakeHandHardwareInterface(lcm_config(), hand, lcm=lcm))
    builder.ExportInput(station.GetInputPort("hand.desired_state"), "desired")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    diagram.get_input_port().FixValue(context, np.zeros(40))
    tactile = lcmt_palmhand_tactile()
    tactile.num_taxels, tactile.pressure = 400, [1.0] * 400
    bus.Publish(DRIVER.tactile_channel, tactile.encode(), 0.0)
    status = lcmt_allegro_status()
    status.num_joints = 19
    for field in ("joint_position_measured", "joint_velocity_estimated", "joint_position_commanded",
                  "joint_torque_commanded"):
        setattr(status, field, [0.0] * 19)
    bus.Publish(DRIVER.status_channel, status.encode(), 0.0)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.01)
    station_context = station.GetMyContextFromRoot(context)
    fault = station.GetOutputPort("hand.fault").Eval(station_context)
    assert fault.active and "lcmt_allegro_status on PALMHAND_STATUS: num_joints is 19, the hand has 20" in fault.reason
    assert np.array_equal(station.GetOutputPort("hand.state").Eval(station_context), np.zeros(40))
    tactile_receiver = station.GetSubsystemByName("tactile_receiver")
    problem = tactile_receiver.GetOutputPort("hand.tactile_problem").Eval(
        tactile_receiver.GetMyContextFromRoot(context))
    assert "lcmt_palmhand_tactile on PALMHAND_TACTILE: 400 taxels (400 pressures), the hand's layout has" in problem
    assert not station.GetOutputPort("hand.tactile_pressure").Eval(station_context).any()


CLOSING = 0.8  # rad beyond the open pose along the closing directions


def sim_and_station(hand, can, grasp):
    """A builder holding the hand-sim (the can placed by ``grasp``, the hand at its joints) and
    the hardware-mode station on one memq:// bus: (builder, config, X_OH, theta, sim, station)."""
    config = lcm_config()
    X_OH, theta = grasp_to_rigid_transform(grasp)
    builder = DiagramBuilder()
    lcm = builder.AddSystem(LcmInterfaceSystem(DrakeLcm("memq://")))
    sim = builder.AddSystem(MakeHandSim(config, hand, can, lcm=lcm, X_WO=X_OH.inverse(), theta=theta))
    station = builder.AddSystem(MakeHandHardwareInterface(config, hand, lcm=lcm))
    return builder, config, X_OH, theta, sim, station


@pytest.fixture(scope="module")
def in_process_run(hand, can, power_grasp):
    return run_in_process(hand, can, power_grasp, CLOSING)


def run_in_process(hand, can, power_grasp, closing):
    """The hand-sim with the can in the power grasp and the hardware station on one memq://
    bus; desired: the open pose for 0.1 s, then a closing target ``closing`` rad further, which
    presses on the can (free, no gravity: the fingers push it away). Logs every status period."""
    builder, config, X_OH, theta, sim, station = sim_and_station(hand, can, power_grasp)
    builder.ExportInput(station.GetInputPort("hand.desired_state"), "hand.desired_state")
    period = DRIVER.status_period
    logs = {(who, name): LogVectorOutput(system.GetOutputPort(name), builder, period)
            for who, system in (("sim", sim), ("hw", station))
            for name in ("hand.state", "hand.tactile_pressure", "hand.contact_wrenches")}
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    port = diagram.GetInputPort("hand.desired_state")
    port.FixValue(context, np.concatenate([theta, np.zeros(20)]))
    start = time.monotonic()
    simulator.AdvanceTo(0.1)
    target = closing_target(hand, theta, closing)
    port.FixValue(context, target)
    simulator.AdvanceTo(0.6)
    wall = time.monotonic() - start
    data = {key: log.FindLog(context).data().T for key, log in logs.items()}
    fault = station.GetOutputPort("hand.fault").Eval(station.GetMyContextFromRoot(context))
    final = {who: system.GetOutputPort("hand.state").Eval(system.GetMyContextFromRoot(context))
             for who, system in (("sim", sim), ("hw", station))}
    return dict(data=data, hand=hand, theta=theta, target=target, fault=fault, wall=wall, final=final, sim=sim,
                context=context)


def lag_error(sim, hw, max_lag=3):
    """(lag in periods, max |hw[k] - sim[k - lag]|) of the best lag in 0..max_lag."""
    errors = [np.abs(hw[lag:] - sim[: len(sim) - lag]).max() for lag in range(max_lag + 1)]
    return int(np.argmin(errors)), float(min(errors))


def test_hardware_station_follows_the_hand_sim(in_process_run):
    run = in_process_run
    print(f"\nin process over memq://: 0.6 s simulated in {run['wall']:.2f} wall s")
    assert not run["fault"].active
    sim, hw = run["data"]["sim", "hand.state"], run["data"]["hw", "hand.state"]
    lag, error = lag_error(sim, hw)
    # The status published at t reaches the station's subscriber at the next step: one period.
    print(f"hand.state: the station's equals the hand-sim's {lag} status period(s) earlier, to {error:.1e}")
    assert 1 <= lag <= 2 and error < 1e-12
    # After settling (0.5 s of closing), the state now agrees with the plant's within 2 mrad.
    final_error = np.abs(run["final"]["hw"][:20] - run["final"]["sim"][:20]).max()
    print(f"hand.state at 0.6 s: station - plant {final_error:.1e} rad")
    assert final_error < 2e-3
    # The hand-sim's plant tracks the commanded closing target: the hand closed.
    sim_system = run["sim"]
    commanded = sim_system.GetOutputPort("hand.desired_state").Eval(sim_system.GetMyContextFromRoot(run["context"]))
    assert np.allclose(commanded, run["target"])
    closed = np.max(run["hand"].closing_direction * (run["final"]["sim"][:20] - run["theta"]))
    assert closed > CLOSING / 2, closed


def test_tactile_arrives_equal_to_the_hand_sims(in_process_run):
    data = in_process_run["data"]
    sim, hw = data["sim", "hand.tactile_pressure"], data["hw", "hand.tactile_pressure"]
    assert sim.max() > 2.0, "the closing hand should press on the can"
    lag, error = lag_error(sim, hw)
    print(f"\ntactile: max pressure {sim.max():.1f} N/cm^2; the station's equals the hand-sim's {lag} period(s) "
          f"earlier, to {error:.1e} N/cm^2 (float32)")
    assert 1 <= lag <= 2 and error <= 1e-6 * sim.max()
    sim_w, hw_w = data["sim", "hand.contact_wrenches"], data["hw", "hand.contact_wrenches"]
    assert np.abs(sim_w).max() > 0
    assert lag_error(sim_w, hw_w) == (lag, 0.0)


def _multicast_works(url) -> str | None:
    """None where a DrakeLcm on ``url`` receives its own message, else why not."""
    try:
        lcm = DrakeLcm(url)
    except Exception as error:  # noqa: BLE001 - any failure means: no multicast here
        return f"no LCM on {url}: {error}"
    got = []
    lcm.Subscribe("PALMGRASP_PROBE", got.append)
    lcm.Publish("PALMGRASP_PROBE", b"probe", None)
    for _ in range(10):
        if lcm.HandleSubscriptions(50) or got:
            break
    return None if got else f"LCM multicast on {url} does not loop back on this machine (route 224.0.0.0/4?)"


@pytest.mark.realtime
@pytest.mark.timeout(120)
def test_hand_sim_in_another_process_over_udp_multicast(hand, can):
    url = f"udpm://239.255.76.67:{random.randint(20000, 30000)}?ttl=0"
    why_not = _multicast_works(url)
    if why_not:
        pytest.skip(why_not)
    lcm = DrakeLcm(url)
    statuses = []
    lcm.Subscribe(DRIVER.status_channel, lambda data: statuses.append(lcmt_allegro_status.decode(data)))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    process = subprocess.Popen([sys.executable, "-m", "diagrams.cli", "hand-sim", "--object", can.id, "--lcm", url,
                                "--duration", "30"], cwd=REPO, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        while len(statuses) < 50 and time.monotonic() < deadline and process.poll() is None:
            lcm.HandleSubscriptions(100)
        assert len(statuses) >= 50, f"no status from hand-sim: {process.poll()} {statuses[:1]}"
        # A command reaches the hand: joint_position_commanded follows it.
        command = lcmt_allegro_command()
        command.num_joints, command.joint_position = 20, (np.asarray(statuses[-1].joint_position_measured)
                                                          + 0.01).tolist()
        lcm.Publish(DRIVER.command_channel, command.encode(), None)
        count, start = len(statuses), time.monotonic()
        while time.monotonic() - start < 1.0:
            lcm.HandleSubscriptions(50)
        lcm.HandleSubscriptions(0)
        rate = (len(statuses) - count) / (time.monotonic() - start)
        print(f"\nhand-sim over {url}: {rate:.0f} status messages per wall second (nominal 250)")
        assert statuses[-1].num_joints == 20
        assert np.allclose(statuses[-1].joint_position_commanded, command.joint_position)
        assert rate > 100
        # The hardware station in this process (its own bus from the config) drives the hand-sim
        # in real time.
        builder = DiagramBuilder()
        station = builder.AddSystem(MakeGraspStation(lcm_config(url), hand, hardware=True))
        target = closing_target(hand, hand.open_pose, 0.3)
        builder.Connect(builder.AddSystem(ConstantVectorSource(target)).get_output_port(),
                        station.GetInputPort("hand.desired_state"))
        simulator = Simulator(builder.Build())
        simulator.set_target_realtime_rate(1.0)
        simulator.AdvanceTo(0.6)
        station_context = station.GetMyContextFromRoot(simulator.get_context())
        assert not station.GetOutputPort("hand.fault").Eval(station_context).active
        theta = station.GetOutputPort("hand.state").Eval(station_context)[:20]
        assert np.max(hand.closing_direction * (theta - hand.open_pose)) > 0.2, theta
        start = time.monotonic()
        while time.monotonic() - start < 0.2:  # the statuses queued meanwhile, then the newest
            lcm.HandleSubscriptions(10)
        assert np.allclose(statuses[-1].joint_position_commanded, target[:20])
    finally:
        process.terminate()
        output, _ = process.communicate(timeout=30)
    assert process.returncode == 0, output
    assert "status messages in" in output and "per wall second" in output


SETTLED_TOLERANCE = 0.02  # rad: the LCM loop adds one status and one command period of latency


def test_a_grasp_over_lcm_matches_the_simulated_station(hand, can, power_grasp, can_runner):
    """The power grasp run by the protocol's closer on the hardware-mode station against the
    hand-sim (hold load and judge on the hand-sim's world) and by the simulated station: the
    same settled joint angles within SETTLED_TOLERANCE and the same outcome."""
    from diagrams.protocol.closer import Phase
    from diagrams.protocol.diagram import AddProtocol

    builder, config, X_OH, theta, sim, station = sim_and_station(hand, can, power_grasp)
    protocol = AddProtocol(builder, station, hand, config, can.mass, world=sim)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    protocol.closer.GetInputPort("hand.preshape").FixValue(protocol.closer.GetMyMutableContextFromRoot(context),
                                                          theta)
    R_WO = X_OH.inverse().rotation().matrix()
    protocol.load.GetInputPort("hold.direction_W").FixValue(protocol.load.GetMyMutableContextFromRoot(context),
                                                           R_WO @ np.array([0.0, 0.0, -1.0]))
    closer_context = protocol.closer.GetMyContextFromRoot(context)
    simulator.Initialize()
    while protocol.closer.phase(closer_context) != Phase.CLOSED:
        simulator.AdvanceTo(context.get_time() + PERIOD)
    settled = sim.GetOutputPort("hand.state").Eval(sim.GetMyContextFromRoot(context))[:20]
    closed_at = protocol.closer.progress(closer_context).closed_at
    simulator.AdvanceTo(closed_at + config.protocol.hold_duration + 2 * PERIOD)
    outcome = protocol.judge.outcome(protocol.judge.GetMyContextFromRoot(context))
    fault = station.GetOutputPort("hand.fault").Eval(station.GetMyContextFromRoot(context))
    assert not fault.active, fault.reason  # a real grasp: no status beyond the limits' tolerance, no NaN

    reference = RolloutRunner(hand, can, verification=True).verify(power_grasp)
    expected = can_runner.run(power_grasp).outcome
    error = np.abs(settled - reference.theta).max()
    print(f"over LCM: closed at {closed_at:.3f} s (station: {reference.closed_at:.3f} s); settled joints within "
          f"{error:.4f} rad; {outcome.reason} with {1e3 * outcome.displacement:.2f} mm "
          f"(station: {expected.reason}, {1e3 * expected.displacement:.2f} mm)")
    assert error < SETTLED_TOLERANCE
    assert outcome is not None and outcome.reason == expected.reason
