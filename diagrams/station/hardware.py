"""The grasp station in hardware mode: a hand over LCM, behind the same ports as the simulation.

``MakeHandHardwareInterface`` is what ``MakeGraspStation(config, hand, hardware=True)``
returns, in the manner of ``manipulation``'s ``MakeHardwareStation(hardware=True)``: LCM
subscribers for the hand's status and tactile messages, a publisher of its command every
``command_period`` s, and a watchdog between the desired state and the command. The hand at
the other end is a real one or ``palmgrasp hand-sim`` (``diagrams.station.hand_sim``). The
config's cameras come over the same bus (`diagrams.station.camera_lcm`).

Messages (``config.hand_driver``, an ``LcmHandDriver``): ``drake.lcmt_allegro_command`` out
on ``command_channel``; ``drake.lcmt_allegro_status`` and
``palmgrasp_lcm.lcmt_palmhand_tactile`` (``diagrams/station/lcmtypes``) in on
``status_channel`` and ``tactile_channel``. Joints are in the hand model's joint order
(``HandSpec.joint_names``), taxels in ``TactileLayout.from_hand(hand)``'s order, link
wrenches in ``HandSpec.tactile_links`` order.

Composing (e.g. the hand-sim and this station in one process over ``memq://``, which is
private to one ``DrakeLcm``): add one ``LcmInterfaceSystem(DrakeLcm("memq://"))`` to the outer
``DiagramBuilder`` and pass it as ``lcm`` to both ``MakeHandSim`` and
``MakeHandHardwareInterface``, then ``AddSystem`` both diagrams; the outer diagram pumps the
bus. A ``lcm`` that is not a system of the diagram is not pumped by the simulator: the
caller must call its ``HandleSubscriptions``.
"""

from __future__ import annotations

import numpy as np
from drake import lcmt_allegro_command, lcmt_allegro_status
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import ApplyLcmBusConfig, LcmPublisherSystem, LcmSubscriberSystem

from diagrams.station.camera_lcm import AddCameraLcmReceivers
from diagrams.station.config import LcmHandDriver, StationConfig, check_station_config
from diagrams.station.lcmtypes.palmgrasp_lcm import lcmt_palmhand_tactile
from diagrams.systems.hand_watchdog import STATUS_LIMIT_TOLERANCE, HandFault, HandWatchdog, count_at, status_problem
from hand_models import HandSpec
from hand_models.tactile_layout import TactileLayout
from learned.tactile.reading import TactileReading

__all__ = ["HandFault", "HandStatusReceiver", "HandTactileReceiver", "MakeHandHardwareInterface",
           "lcm_hand_driver", "rest_position", "tactile_problem"]


def lcm_hand_driver(config: StationConfig, what: str) -> LcmHandDriver:
    """``config.hand_driver``, which must be an ``LcmHandDriver`` on a bus of ``lcm_buses``."""
    check_station_config(config, what)
    driver = config.hand_driver
    if not isinstance(driver, LcmHandDriver):
        raise ValueError(f"{what}: config.hand_driver must be an LcmHandDriver (a hand over LCM), got "
                         f"{type(driver).__name__}")
    return driver


def rest_position(hand: HandSpec) -> np.ndarray:
    """The finite pose the watchdog holds on a trip where no usable status ever came and no
    ``safe_position`` is given: the hand's open pose (``HandSpec.open_pose``) clipped into its
    joint limits."""
    return np.clip(np.asarray(hand.open_pose, dtype=float), hand.lower, hand.upper)


def lcm_url_problem(url: str) -> str | None:
    """Why liblcm cannot open ``url``, in its own words where it gives them ("LCM provider
    "bogus" not found", "Bad multicast IP address ..."); None where it opens. ``DrakeLcm``
    itself accepts such a URL and then drops every message, so this asks the liblcm that
    Drake ships (``lcm_create``, then ``lcm_destroy``); None where that library cannot be
    found (nothing to check with)."""
    import ctypes
    import os
    import tempfile
    from pathlib import Path

    import pydrake

    library = Path(pydrake.__file__).parent / "lib" / "libdrake_vendor_lcm.so"
    try:
        lcm = ctypes.CDLL(str(library))
        create, destroy = lcm.drake_vendor_lcm_create, lcm.drake_vendor_lcm_destroy
    except (OSError, AttributeError):
        return None
    create.restype, create.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
    destroy.restype, destroy.argtypes = None, [ctypes.c_void_p]
    with tempfile.TemporaryFile() as said:  # liblcm says why on stderr (fd 2): keep it for the message
        saved = os.dup(2)
        try:
            os.dup2(said.fileno(), 2)
            handle = create(url.encode())
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        said.seek(0)
        words = " ".join(said.read().decode(errors="replace").replace("Error:", "").split())
    if handle:
        destroy(handle)
        return None
    return f"liblcm cannot open it ({words})" if words else "liblcm cannot open it"


def check_lcm_url(url: str, what: str) -> None:
    """A ValueError "``what`` '``url``': liblcm cannot open it (...)" where `lcm_url_problem`
    finds one."""
    problem = lcm_url_problem(url)
    if problem:
        raise ValueError(f"{what} '{url}': {problem}")


def driver_lcm(builder: DiagramBuilder, config: StationConfig, driver: LcmHandDriver, lcm=None):
    """The DrakeLcmInterface to use: ``lcm`` where given, else the driver's bus added to
    ``builder`` with ``ApplyLcmBusConfig`` (so that the diagram pumps it); a ValueError naming
    the bus's URL where liblcm cannot open it (`check_lcm_url`)."""
    if lcm is not None:
        return lcm
    check_lcm_url(config.lcm_buses[driver.lcm_bus].lcm_url, f"lcm_buses.{driver.lcm_bus}.lcm_url")
    buses = ApplyLcmBusConfig({driver.lcm_bus: config.lcm_buses[driver.lcm_bus]}, builder)
    return buses.Find("hand_driver", driver.lcm_bus)


def tactile_problem(message, num_taxels: int, num_links: int, channel: str) -> str | None:
    """Why ``message`` (a ``palmgrasp_lcm.lcmt_palmhand_tactile``) is not a usable tactile
    reading, in words naming ``channel``; None where it is one. A usable one has
    ``num_taxels`` finite pressures and 0 (the hand reports no wrenches) or ``num_links``
    finite link wrenches of 6 values each. The empty message a subscriber holds before any has
    arrived (0 taxels and 0 links) is not usable either: "no tactile message yet"."""
    what = f"lcmt_palmhand_tactile on {channel}"
    if message.num_taxels == 0 and message.num_links == 0:
        return f"{what}: no tactile message yet"
    if message.num_taxels != num_taxels or len(message.pressure) != num_taxels:
        return (f"{what}: {message.num_taxels} taxels ({len(message.pressure)} pressures), the hand's layout has "
                f"{num_taxels}")
    if message.num_links not in (0, num_links) or len(message.wrench) != message.num_links or any(
            len(row) != 6 for row in message.wrench):
        return (f"{what}: {message.num_links} link wrenches ({len(message.wrench)} rows), expected 0 or {num_links} "
                f"(the tactile links) of 6 values")
    pressure = np.asarray(message.pressure, dtype=float)
    if not np.isfinite(pressure).all():
        return f"{what}: pressure is not finite at {count_at(np.flatnonzero(~np.isfinite(pressure)), 'taxel')}"
    wrench = np.asarray(message.wrench, dtype=float).reshape(-1, 6)
    if not np.isfinite(wrench).all():
        return f"{what}: wrench is not finite at {count_at(np.flatnonzero(~np.isfinite(wrench).all(axis=1)), 'link')}"
    return None


class HandStatusReceiver(LeafSystem):
    """Decodes the hand's ``lcmt_allegro_status`` into the station's joint state.

    .. pydrake_system::

        name: HandStatusReceiver
        input_ports:
        - lcmt_allegro_status
        output_ports:
        - hand.state

    ``hand.state`` is [joint_position_measured (n), joint_velocity_estimated (n)] of the status
    where it is usable (`status_problem`: ``num_joints`` joints and entries, all finite, the
    positions within ``limit_tolerance`` rad of [``lower``, ``upper``]); where the status is
    not usable, the last usable one's, kept at every simulator step (a per-step unrestricted
    update); zeros until a usable status has arrived. A malformed or non-finite status never
    raises and never reaches ``hand.state``: the watchdog (``hand.fault``) reports it.
    """

    def __init__(self, num_joints: int, channel: str = "status", lower=None, upper=None,
                 limit_tolerance: float = STATUS_LIMIT_TOLERANCE):
        super().__init__()
        self._n, self._channel = num_joints, channel
        self._lower, self._upper, self._tolerance = lower, upper, limit_tolerance
        self._last = self.DeclareAbstractState(AbstractValue.Make(np.zeros(2 * num_joints)))
        self.DeclareAbstractInputPort("lcmt_allegro_status", AbstractValue.Make(lcmt_allegro_status()))
        self.DeclareVectorOutputPort("hand.state", 2 * num_joints, self._calc,
                                     {self.all_input_ports_ticket(), self.abstract_state_ticket(self._last)})
        self.DeclarePerStepUnrestrictedUpdateEvent(self._keep)

    def _usable(self, context) -> np.ndarray | None:
        status = self.get_input_port().Eval(context)
        if status.num_joints == 0 or status_problem(status, self._n, self._channel, self._lower, self._upper,
                                                    self._tolerance) is not None:
            return None
        return np.concatenate([status.joint_position_measured, status.joint_velocity_estimated]).astype(float)

    def _keep(self, context, state):
        x = self._usable(context)
        if x is not None:
            state.get_mutable_abstract_state(self._last).set_value(x)

    def _calc(self, context, output):
        x = self._usable(context)
        output.SetFromVector(context.get_abstract_state(self._last).get_value() if x is None else x)


class HandTactileReceiver(LeafSystem):
    """Decodes the hand's ``lcmt_palmhand_tactile`` into the station's tactile outputs.

    .. pydrake_system::

        name: HandTactileReceiver
        input_ports:
        - lcmt_palmhand_tactile
        output_ports:
        - hand.tactile_pressure
        - hand.tactile
        - hand.contact_wrenches
        - hand.tactile_problem

    ``hand.tactile_pressure`` holds the layout's T taxel pressures (N/cm^2); ``hand.tactile``
    the same as a `TactileReading` with zero normals (a hand reports no contact normals);
    ``hand.contact_wrenches`` the (num_links * 6) vector [tau_LLo_L (3), f_L (3)] per tactile
    link, zeros where the hand reports no wrenches. They come from the message where it is
    usable (`tactile_problem`), else from the last usable one, kept at every simulator step (a
    per-step unrestricted update); zeros until a usable message has arrived.
    ``hand.tactile_problem`` says why the newest message is not usable ("" while it is, or
    before one has arrived): the watchdog trips on it, so a malformed or non-finite message
    never raises and never reaches the outputs.
    """

    def __init__(self, layout: TactileLayout, num_links: int, channel: str = "tactile"):
        super().__init__()
        self._layout, self._links, self._channel = layout, num_links, channel
        T = layout.num_taxels
        self._last = self.DeclareAbstractState(AbstractValue.Make((np.zeros(T), np.zeros(6 * num_links))))
        self.DeclareAbstractInputPort("lcmt_palmhand_tactile", AbstractValue.Make(lcmt_palmhand_tactile()))
        inputs = {self.all_input_ports_ticket(), self.abstract_state_ticket(self._last)}
        empty = TactileReading.from_taxels(layout, np.zeros(T))
        self.DeclareVectorOutputPort("hand.tactile_pressure", T, self._calc_pressure, inputs)
        self.DeclareAbstractOutputPort("hand.tactile", lambda: AbstractValue.Make(empty), self._calc_reading, inputs)
        self.DeclareVectorOutputPort("hand.contact_wrenches", 6 * num_links, self._calc_wrenches, inputs)
        self.DeclareAbstractOutputPort("hand.tactile_problem", lambda: AbstractValue.Make(""), self._calc_problem,
                                       {self.all_input_ports_ticket()})
        self.DeclarePerStepUnrestrictedUpdateEvent(self._keep)

    def _problem(self, message) -> str | None:
        return tactile_problem(message, self._layout.num_taxels, self._links, self._channel)

    def _reading(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(pressure (T), wrenches (6 * num_links)) of the newest usable message."""
        message = self.get_input_port().Eval(context)
        if self._problem(message) is not None:
            return context.get_abstract_state(self._last).get_value()
        wrench = np.asarray(message.wrench, dtype=float).reshape(-1)
        return np.asarray(message.pressure, dtype=float), wrench if len(wrench) else np.zeros(6 * self._links)

    def _keep(self, context, state):
        state.get_mutable_abstract_state(self._last).set_value(self._reading(context))

    def _calc_pressure(self, context, output):
        output.SetFromVector(self._reading(context)[0])

    def _calc_reading(self, context, output):
        pressure = self.GetOutputPort("hand.tactile_pressure").Eval(context)
        output.set_value(TactileReading.from_taxels(self._layout, pressure))

    def _calc_wrenches(self, context, output):
        output.SetFromVector(self._reading(context)[1])

    def _calc_problem(self, context, output):
        message = self.get_input_port().Eval(context)
        empty = message.num_taxels == 0 and message.num_links == 0
        output.set_value("" if empty else self._problem(message) or "")


def MakeHandHardwareInterface(config: StationConfig, hand: HandSpec, lcm=None):
    """The station's hardware mode: the hand over LCM behind the simulation's hand ports.

    .. pydrake_system::

        name: GraspStation
        input_ports:
        - hand.desired_state
        output_ports:
        - hand.state
        - hand.tactile_pressure
        - hand.tactile
        - hand.contact_wrenches
        - hand.fault
        - <camera>.depth_image (per configured camera)
        - <camera>.point_cloud (per configured camera)

    Port names and sizes are the simulation's (``MakeGraspStation(hardware=False)``):
    ``hand.desired_state`` (2n: its positions are sent, its velocities ignored),
    ``hand.state`` (2n, from the status), ``hand.tactile_pressure`` (T), ``hand.tactile``
    (`TactileReading`, zero normals) and ``hand.contact_wrenches`` (16 x 6, zeros where the hand
    reports none). ``hand.fault`` (a `HandFault`) exists in hardware mode only: the watchdog's
    verdict on a status that stopped, a status that is malformed, not finite or beyond the
    joint limits (``hand.state`` then keeps the last usable status), or a desired state that is
    not finite; tripped, the command holds ``safe_position``, the last usable measured
    position or `rest_position` (in that order of preference). Commands are clipped into the
    hand's joint limits and are always finite. Subsystems:
    ``status_subscriber``, ``tactile_subscriber``, ``status_receiver``, ``tactile_receiver``,
    ``watchdog`` (`HandWatchdog`, updated every ``command_period``), ``command_publisher``
    (every ``command_period``) and, unless ``lcm`` is given, the bus's LcmInterfaceSystem.
    Each camera of ``config.cameras`` adds ``<name>.depth_image`` and ``<name>.point_cloud``
    (in W), as the simulated cameras do, from its images on ``lcm``
    (`diagrams.station.camera_lcm.AddCameraLcmReceivers`; before the first image they are an
    error naming the channel: wait for one with `wait_for_camera_image`).

    ``lcm``: a DrakeLcmInterface to use instead of ``config.lcm_buses[driver.lcm_bus]``, e.g.
    an ``LcmInterfaceSystem`` the caller added to an outer diagram (see the module docstring).
    A ValueError where ``config.hand_driver`` is not an ``LcmHandDriver``.
    """
    driver = lcm_hand_driver(config, "MakeHandHardwareInterface")
    n = hand.num_joints
    if len(driver.safe_position) == n and hand.check_theta(driver.safe_position, tol=0.0):
        raise ValueError(f"hand_driver.safe_position: outside the joint limits at "
                         f"{', '.join(hand.check_theta(driver.safe_position, tol=0.0))}")
    layout = TactileLayout.from_hand(hand)
    builder = DiagramBuilder()
    lcm = driver_lcm(builder, config, driver, lcm)

    status_sub = builder.AddNamedSystem("status_subscriber", LcmSubscriberSystem.Make(
        driver.status_channel, lcmt_allegro_status, lcm))
    tactile_sub = builder.AddNamedSystem("tactile_subscriber", LcmSubscriberSystem.Make(
        driver.tactile_channel, lcmt_palmhand_tactile, lcm))
    status = builder.AddNamedSystem("status_receiver", HandStatusReceiver(
        n, driver.status_channel, hand.lower, hand.upper))
    tactile = builder.AddNamedSystem("tactile_receiver", HandTactileReceiver(
        layout, len(hand.tactile_links), driver.tactile_channel))
    watchdog = builder.AddNamedSystem("watchdog", HandWatchdog(
        n, driver.command_period, driver.status_timeout, driver.safe_position, driver.status_channel,
        lower=hand.lower, upper=hand.upper, rest_position=rest_position(hand), joint_names=hand.joint_names,
        tactile=True))
    publisher = builder.AddNamedSystem("command_publisher", LcmPublisherSystem.Make(
        driver.command_channel, lcmt_allegro_command, lcm, publish_period=driver.command_period))
    builder.Connect(status_sub.get_output_port(), status.get_input_port())
    builder.Connect(status_sub.get_output_port(), watchdog.GetInputPort("hand.status"))
    builder.Connect(tactile_sub.get_output_port(), tactile.get_input_port())
    builder.Connect(tactile.GetOutputPort("hand.tactile_problem"), watchdog.GetInputPort("hand.tactile_problem"))
    builder.Connect(watchdog.GetOutputPort("hand.command"), publisher.get_input_port())

    builder.ExportInput(watchdog.GetInputPort("hand.desired_state"), "hand.desired_state")
    builder.ExportOutput(status.get_output_port(), "hand.state")
    for name in ("hand.tactile_pressure", "hand.tactile", "hand.contact_wrenches"):
        builder.ExportOutput(tactile.GetOutputPort(name), name)
    builder.ExportOutput(watchdog.GetOutputPort("hand.fault"), "hand.fault")
    AddCameraLcmReceivers(builder, config.cameras, lcm)
    diagram = builder.Build()
    diagram.set_name("GraspStation")
    return diagram
