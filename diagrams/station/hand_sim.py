"""A simulated hand over LCM: the simulation station speaking the hardware station's messages.

``MakeHandSim`` wraps ``MakeGraspStation(hardware=False)`` the way Drake's Allegro hand
simulation (``examples/allegro_hand``) wraps its plant: an ``LcmSubscriberSystem`` for the
``lcmt_allegro_command`` on ``command_channel``, the commanded positions into the plant's PD
actuators, and ``lcmt_allegro_status`` and ``lcmt_palmhand_tactile`` published every
``status_period`` s on ``status_channel`` and ``tactile_channel``. ``palmgrasp hand-sim``
(`run_hand_sim`) runs it in real time, so that a hardware-mode station
(`diagrams.station.hardware`) in another process drives it as it would a real hand.

Composing in one process (the lead's equivalence tests): one outer ``DiagramBuilder``, one
``lcm = builder.AddSystem(LcmInterfaceSystem(DrakeLcm("memq://")))``, then
``builder.AddSystem(MakeHandSim(config, hand, asset, lcm=lcm, X_WO=..., theta=...))`` and
``builder.AddSystem(MakeGraspStation(config, hand, hardware=True, lcm=lcm))``; the closer (or
any controller) drives the hardware station's hand ports, and the hold load and judge read
the hand-sim's simulation-only ports (``object.applied_force`` in; ``object.state``,
``contact_results`` out). The hand-sim's plant is
``hand_sim.GetSubsystemByName("station").GetSubsystemByName("plant")``. Both diagrams use the
same ``config`` (its ``hand_driver`` an ``LcmHandDriver``, for the channels and periods).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import signal
import time

import numpy as np
from drake import lcmt_allegro_command, lcmt_allegro_status
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem

from diagrams.station.camera_lcm import AddCameraLcmPublishers
from diagrams.station.config import SimHandDriver, StationConfig
from diagrams.station.hardware import check_lcm_url, driver_lcm, lcm_hand_driver
from diagrams.station.lcmtypes.palmgrasp_lcm import lcmt_palmhand_tactile
from diagrams.station.station import MakeGraspStation
from hand_models import HandSpec
from hand_models.palm_anchor import palm_anchor_H
from hand_models.tactile_layout import TactileLayout
from object_models import ObjectAsset

_log = logging.getLogger(__name__)

OBJECT_STANDOFF = 0.01  # m between the default object's bounding box and the palm anchor, along +z_H


class HandCommandReceiver(LeafSystem):
    """The hand's side of ``lcmt_allegro_command``: the last non-empty command's positions as
    the plant's desired state.

    .. pydrake_system::

        name: HandCommandReceiver
        input_ports:
        - lcmt_allegro_command
        - hand.state
        output_ports:
        - hand.desired_state

    ``hand.desired_state`` is [theta_commanded (n), 0 (n)]; theta_commanded is the positions
    of the last command with ``num_joints`` > 0, read every ``period`` s (a periodic discrete
    update), and before any the positions of ``hand.state`` (the plant's [theta, theta_dot])
    when the context was initialised (``Simulator.Initialize``; ``theta0`` in a context not
    yet initialised), so the hand holds still. As a real hand's firmware would, it clips a
    command into the joint limits [``lower``, ``upper``] (rad; unbounded where None) and
    ignores a command it cannot take, keeping its last good one: an empty command
    (``num_joints`` = 0, a watchdog's before any status) silently; one with another number of
    joints or positions, or with positions not all finite (NaN or inf, which would poison the
    plant), logged at WARNING (once per kind, naming ``channel``).
    """

    def __init__(self, num_joints: int, period: float, channel: str = "command", theta0=None, lower=None,
                 upper=None):
        super().__init__()
        self._n, self._channel, self._warned = num_joints, channel, set()
        self._lower = np.full(num_joints, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        self._upper = np.full(num_joints, np.inf) if upper is None else np.asarray(upper, dtype=float)
        self._theta = self.DeclareDiscreteState(np.zeros(num_joints) if theta0 is None else np.asarray(theta0, float))
        self.DeclareAbstractInputPort("lcmt_allegro_command", AbstractValue.Make(lcmt_allegro_command()))
        self.DeclareVectorInputPort("hand.state", 2 * num_joints)
        self.DeclareVectorOutputPort("hand.desired_state", 2 * num_joints, self._calc,
                                     {self.discrete_state_ticket(self._theta)})
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _initialize(self, context, state):
        theta = self.GetInputPort("hand.state").Eval(context)[: self._n]
        state.get_mutable_vector(self._theta).SetFromVector(theta)

    def hold(self, context, theta) -> None:
        """Holds ``theta`` until the next command, in the receiver's ``context`` (whoever moved
        the hand's joints there between two steps: `diagrams.station.palm_lcm.HandSimPalm`)."""
        context.get_mutable_discrete_state(self._theta).SetFromVector(np.asarray(theta, dtype=float))

    def _update(self, context, state):
        command = self.GetInputPort("lcmt_allegro_command").Eval(context)
        if command.num_joints == 0:
            return
        if command.num_joints != self._n or len(command.joint_position) != self._n:
            return self._ignore(context, "size", f"num_joints {command.num_joints} with "
                                f"{len(command.joint_position)} positions, the hand has {self._n} joints")
        theta = np.asarray(command.joint_position, dtype=float)
        if not np.isfinite(theta).all():
            return self._ignore(context, "finite", "non-finite positions")
        state.get_mutable_vector(self._theta).SetFromVector(np.clip(theta, self._lower, self._upper))

    def _ignore(self, context, kind: str, why: str) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            _log.warning("hand-sim: ignored a command on %s with %s (at t = %.3f s); holding the last good one",
                         self._channel, why, context.get_time())

    def _calc(self, context, output):
        output.SetFromVector(np.concatenate([context.get_discrete_state(self._theta).value(), np.zeros(self._n)]))


class HandStatusSender(LeafSystem):
    """The hand's ``lcmt_allegro_status``, from the plant's state and the desired state.

    .. pydrake_system::

        name: HandStatusSender
        input_ports:
        - hand.state
        - hand.desired_state
        output_ports:
        - lcmt_allegro_status

    utime is the diagram time in us; ``joint_position_measured`` / ``joint_velocity_estimated``
    are ``hand.state``, ``joint_position_commanded`` the desired positions, and
    ``joint_torque_commanded`` the PD law of the plant's actuators, clamp(kp (theta_d - theta)
    + kd (theta_dot_d - theta_dot), +-effort limit), an estimate (the station does not export
    the plant's actuation). ``messages`` counts the distinct utimes it has output (one per
    publish).
    """

    def __init__(self, hand: HandSpec):
        super().__init__()
        self._hand, self._n = hand, hand.num_joints
        self.messages, self._last_utime = 0, None
        self.DeclareVectorInputPort("hand.state", 2 * self._n)
        self.DeclareVectorInputPort("hand.desired_state", 2 * self._n)
        self.DeclareAbstractOutputPort("lcmt_allegro_status", lambda: AbstractValue.Make(lcmt_allegro_status()),
                                       self._calc, {self.all_input_ports_ticket(), self.time_ticket()})

    def _calc(self, context, output):
        n, hand = self._n, self._hand
        x = np.asarray(self.GetInputPort("hand.state").Eval(context))
        x_d = np.asarray(self.GetInputPort("hand.desired_state").Eval(context))
        torque = np.clip(hand.kp * (x_d[:n] - x[:n]) + hand.kd * (x_d[n:] - x[n:]),
                         -hand.effort_limits, hand.effort_limits)
        message = lcmt_allegro_status()
        message.utime = int(round(context.get_time() * 1e6))
        message.num_joints = n
        message.joint_position_measured = x[:n].tolist()
        message.joint_velocity_estimated = x[n:].tolist()
        message.joint_position_commanded = x_d[:n].tolist()
        message.joint_torque_commanded = torque.tolist()
        if message.utime != self._last_utime:
            self.messages, self._last_utime = self.messages + 1, message.utime
        output.set_value(message)


class HandTactileSender(LeafSystem):
    """The hand's ``lcmt_palmhand_tactile``, from the simulated skin and link wrenches.

    .. pydrake_system::

        name: HandTactileSender
        input_ports:
        - hand.tactile_pressure
        - hand.contact_wrenches
        output_ports:
        - lcmt_palmhand_tactile

    utime is the diagram time in us; ``pressure`` the T taxel pressures (N/cm^2, sent as
    float32), ``wrench`` one row [tau_LLo_L (3), f_L (3)] per tactile link.
    """

    def __init__(self, num_taxels: int, num_links: int):
        super().__init__()
        self._links = num_links
        self.DeclareVectorInputPort("hand.tactile_pressure", num_taxels)
        self.DeclareVectorInputPort("hand.contact_wrenches", 6 * num_links)
        self.DeclareAbstractOutputPort("lcmt_palmhand_tactile", lambda: AbstractValue.Make(lcmt_palmhand_tactile()),
                                       self._calc, {self.all_input_ports_ticket(), self.time_ticket()})

    def _calc(self, context, output):
        pressure = np.asarray(self.GetInputPort("hand.tactile_pressure").Eval(context))
        wrench = np.asarray(self.GetInputPort("hand.contact_wrenches").Eval(context)).reshape(self._links, 6)
        message = lcmt_palmhand_tactile()
        message.utime = int(round(context.get_time() * 1e6))
        message.num_taxels = len(pressure)
        message.pressure = pressure.tolist()
        message.num_links = self._links
        message.wrench = [row.tolist() for row in wrench]
        output.set_value(message)


def default_object_pose(hand: HandSpec, asset: ObjectAsset) -> RigidTransform:
    """X_WO of an object in front of the palm (X_WH = I): unrotated (R_WO = I), its bounding
    box (of ``asset.points_O``) centred on the palm anchor ``palm_anchor_H(hand)`` in x and y
    and ``OBJECT_STANDOFF`` (1 cm) above it along +z_H, clear of the open hand's palm."""
    points = np.asarray(asset.points_O)
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = palm_anchor_H(hand) + np.array([0.0, 0.0, (hi[2] - lo[2]) / 2 + OBJECT_STANDOFF])
    return RigidTransform(centre - (lo + hi) / 2)


def object_pose_at(asset: ObjectAsset, p_W) -> RigidTransform:
    """X_WO of the object unrotated (R_WO = I) with its bounding box (of ``asset.points_O``)
    centred at ``p_W`` (3, m); a ValueError unless three finite numbers."""
    p_W = np.asarray(p_W, dtype=float)
    if p_W.shape != (3,) or not np.isfinite(p_W).all():
        raise ValueError(f"--object-at {p_W.tolist()}: must be three finite numbers (m, in W)")
    points = np.asarray(asset.points_O)
    return RigidTransform(p_W - (points.min(axis=0) + points.max(axis=0)) / 2)


def MakeHandSim(config: StationConfig, hand: HandSpec, asset: ObjectAsset, lcm=None, X_WO=None, theta=None):
    """The simulated hand on LCM, named ``HandSim``.

    .. pydrake_system::

        name: HandSim
        input_ports:
        - object.applied_force
        output_ports:
        - hand.desired_state
        - every output of the simulation station, under its name (hand.state, hand.tactile,
          hand.tactile_pressure, hand.contact_wrenches, object.pose, object.state,
          contact_results, body_poses, query_object, <camera>.depth_image,
          <camera>.point_cloud)

    Subsystems: ``station`` (``MakeGraspStation(hardware=False)`` with ``config`` but a
    ``SimHandDriver``), ``command_subscriber`` -> ``command_receiver`` (`HandCommandReceiver`,
    updated every plant step) -> the station's ``hand.desired_state``, ``status_sender`` ->
    ``status_publisher`` and ``tactile_sender`` -> ``tactile_publisher`` (every
    ``status_period``), per camera of ``config.cameras`` ``camera_<name>_to_lcm`` ->
    ``camera_<name>_publisher`` (its depth images as Drake's ``lcmt_image_array``, every 1 /
    ``fps``: `diagrams.station.camera_lcm.AddCameraLcmPublishers`), and, unless ``lcm`` is
    given, the bus's LcmInterfaceSystem.
    ``hand.desired_state`` (out) is what the plant tracks; the station's outputs are the
    ground truth a hardware-mode station sees through LCM.

    ``config.hand_driver`` must be an ``LcmHandDriver`` (channels, periods, bus); ``lcm``, as
    for ``MakeHandHardwareInterface``, replaces its bus. The plant's default state is the
    hand at ``theta`` (default: ``hand.open_pose``), at rest, and the object at ``X_WO``
    (default: `default_object_pose`, in front of the palm), at rest.
    """
    driver = lcm_hand_driver(config, "MakeHandSim")
    n = hand.num_joints
    layout = TactileLayout.from_hand(hand)
    builder = DiagramBuilder()
    lcm = driver_lcm(builder, config, driver, lcm)
    sim_config = dataclasses.replace(config, hand_driver=SimHandDriver())
    station = builder.AddNamedSystem("station", MakeGraspStation(sim_config, hand, asset, hardware=False, tactile=True))
    plant = station.GetSubsystemByName("plant")
    theta = hand.open_pose if theta is None else np.asarray(theta, dtype=float)
    if theta.shape != (n,):
        raise ValueError(f"MakeHandSim: theta must have shape ({n},), got {theta.shape}")
    plant.SetDefaultPositions(plant.GetModelInstanceByName("hand"), theta)
    X_WO = default_object_pose(hand, asset) if X_WO is None else X_WO
    plant.SetDefaultFloatingBaseBodyPose(plant.GetBodyByName("object"), RigidTransform(X_WO))

    command_sub = builder.AddNamedSystem("command_subscriber", LcmSubscriberSystem.Make(
        driver.command_channel, lcmt_allegro_command, lcm))
    receiver = builder.AddNamedSystem("command_receiver", HandCommandReceiver(
        n, config.plant.time_step, driver.command_channel, theta0=theta, lower=hand.lower, upper=hand.upper))
    status = builder.AddNamedSystem("status_sender", HandStatusSender(hand))
    tactile = builder.AddNamedSystem("tactile_sender", HandTactileSender(layout.num_taxels, len(hand.tactile_links)))
    status_pub = builder.AddNamedSystem("status_publisher", LcmPublisherSystem.Make(
        driver.status_channel, lcmt_allegro_status, lcm, publish_period=driver.status_period))
    tactile_pub = builder.AddNamedSystem("tactile_publisher", LcmPublisherSystem.Make(
        driver.tactile_channel, lcmt_palmhand_tactile, lcm, publish_period=driver.status_period))

    builder.Connect(command_sub.get_output_port(), receiver.GetInputPort("lcmt_allegro_command"))
    builder.Connect(station.GetOutputPort("hand.state"), receiver.GetInputPort("hand.state"))
    builder.Connect(receiver.get_output_port(), station.GetInputPort("hand.desired_state"))
    builder.Connect(station.GetOutputPort("hand.state"), status.GetInputPort("hand.state"))
    builder.Connect(receiver.get_output_port(), status.GetInputPort("hand.desired_state"))
    builder.Connect(status.get_output_port(), status_pub.get_input_port())
    builder.Connect(station.GetOutputPort("hand.tactile_pressure"), tactile.GetInputPort("hand.tactile_pressure"))
    builder.Connect(station.GetOutputPort("hand.contact_wrenches"), tactile.GetInputPort("hand.contact_wrenches"))
    builder.Connect(tactile.get_output_port(), tactile_pub.get_input_port())
    AddCameraLcmPublishers(builder, station, config.cameras, lcm)

    builder.ExportOutput(receiver.get_output_port(), "hand.desired_state")
    for i in range(station.num_output_ports()):
        port = station.get_output_port(i)
        if port.get_name() != "hand.desired_state":
            builder.ExportOutput(port, port.get_name())
    for i in range(station.num_input_ports()):
        port = station.get_input_port(i)
        if port.get_name() != "hand.desired_state":
            builder.ExportInput(port, port.get_name())
    diagram = builder.Build()
    diagram.set_name("HandSim")
    return diagram


def run_hand_sim(object_id: str | None = None, lcm_url: str | None = None, duration: float | None = None,
                 config: StationConfig | str | None = None, object_at=None, restore: bool = False,
                 out=print) -> dict:
    """``palmgrasp hand-sim``: ``MakeHandSim`` for object ``object_id`` (default: the bundled
    can) placed by `default_object_pose` or, with ``object_at`` (3, m in W), unrotated with its
    bounding box centred there (`object_pose_at`: e.g. in a camera's view, away from the hand,
    for ``palmgrasp pick``), under a Simulator at real-time rate 1.0, until Ctrl-C
    (SIGINT or SIGTERM) or ``duration`` s of simulated time. ``config`` (a StationConfig or a
    YAML path; default: the packaged one) gets an ``LcmHandDriver`` with its defaults where it
    has a simulated one; ``lcm_url`` replaces the driver's bus URL. Returns (and prints) the
    status messages published, the wall and simulated time, the status rate per wall second
    and the real-time rate reached. Between steps of 0.02 s it answers palm requests
    (`diagrams.station.palm_lcm.HandSimPalm`: the simulated world moves the object for the
    welded palm, the object staying where the last close left it, floating; ``restore`` puts it
    back where it started before each trial, a labelled simulation idealisation). It serves one
    pick: a second pick's first request is not answered, and it prints why.

    A ValueError (one line, naming the option) before anything is built where ``duration`` is
    not a positive number of seconds (NaN, 0 or negative; inf runs until Ctrl-C) or where
    liblcm cannot open the bus's URL (``lcm_url`` or the config's)."""
    from pydrake.lcm import DrakeLcm, DrakeLcmParams
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.lcm import LcmInterfaceSystem

    from diagrams.station.config import LcmHandDriver, load_station_config
    from diagrams.station.palm_lcm import HandSimPalm
    from object_models import DEFAULT_OBJECT_ID, ObjectLibrary

    if duration is not None and not (isinstance(duration, (int, float)) and duration > 0):
        shown = f"{duration:g}" if isinstance(duration, (int, float)) else repr(duration)
        raise ValueError(f"--duration {shown}: must be a positive number of simulated seconds "
                         f"(leave it out to run until Ctrl-C)")
    if lcm_url is not None:
        check_lcm_url(lcm_url, "--lcm")
    object_id = DEFAULT_OBJECT_ID if object_id is None else object_id
    config = config if isinstance(config, StationConfig) else load_station_config(config)
    if not isinstance(config.hand_driver, LcmHandDriver):
        config = dataclasses.replace(config, hand_driver=LcmHandDriver())
    driver = config.hand_driver
    if lcm_url is not None:
        config = dataclasses.replace(config, lcm_buses={**config.lcm_buses,
                                                        driver.lcm_bus: DrakeLcmParams(lcm_url=lcm_url)})
    elif driver.lcm_bus not in config.lcm_buses:
        raise ValueError(f"hand-sim: hand_driver.lcm_bus '{driver.lcm_bus}' is not one of lcm_buses "
                         f"{sorted(config.lcm_buses)}")
    if lcm_url is None:
        check_lcm_url(config.lcm_buses[driver.lcm_bus].lcm_url, f"lcm_buses.{driver.lcm_bus}.lcm_url")
    hand = HandSpec.load()
    asset = ObjectLibrary.default().load(object_id)
    X_WO = default_object_pose(hand, asset) if object_at is None else object_pose_at(asset, object_at)
    url = config.lcm_buses[driver.lcm_bus].lcm_url
    lcm = DrakeLcm(url)
    builder = DiagramBuilder()
    hand_sim = builder.AddNamedSystem("hand_sim", MakeHandSim(config, hand, asset, builder.AddSystem(
        LcmInterfaceSystem(lcm)), X_WO=X_WO))
    diagram = builder.Build()
    status = hand_sim.GetSubsystemByName("status_sender")
    palm = HandSimPalm(hand_sim, lcm, X_WO, hand.num_joints, restore=restore)
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(1.0)
    simulator.Initialize()
    out(f"hand-sim: object {object_id} on {url}: command {driver.command_channel}, status "
        f"{driver.status_channel}, tactile {driver.tactile_channel} every {driver.status_period:g} s", flush=True)
    stop = {"now": False}

    def request_stop(signum, frame):
        stop["now"] = True

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    start = time.monotonic()
    try:
        end = math.inf if duration is None else float(duration)
        refused_shown = 0
        while not stop["now"] and simulator.get_context().get_time() < end - 1e-9:
            simulator.AdvanceTo(min(end, simulator.get_context().get_time() + 0.02))
            if palm.answer(simulator.get_mutable_context()):
                out(f"hand-sim: palm at trial {palm.palm.drift[-1].trial} (the object had moved "
                    f"{1e3 * palm.palm.drift[-1].distance:.1f} mm)", flush=True)
            while len(palm.refused) > refused_shown:
                out(f"hand-sim: not answering trial {palm.refused[refused_shown]} after trial {palm.answered}: a "
                    f"hand-sim serves one pick (its object is where that pick left it); restart it for the next",
                    flush=True)
                refused_shown += 1
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    wall = time.monotonic() - start
    sim_time = simulator.get_context().get_time()
    report = {"status_messages": status.messages, "wall_s": wall, "sim_s": sim_time,
              "status_rate_hz": status.messages / wall if wall > 0 else 0.0,
              "realtime_rate": sim_time / wall if wall > 0 else 0.0}
    out(f"hand-sim: {status.messages} status messages in {wall:.2f} wall s: {report['status_rate_hz']:.1f} "
        f"per wall second (nominal {1 / driver.status_period:.0f}); real-time rate {report['realtime_rate']:.2f}",
        flush=True)
    return report
