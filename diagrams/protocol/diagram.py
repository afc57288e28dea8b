"""Protocol v1 as systems beside the station: the hand closer, and in simulation the hold load
and the judge (``docs/protocol.md``, phases 2-5).

``AddProtocol`` wires them to a station in a builder; ``MakeProtocolDiagram`` builds the
simulated station and the protocol as one diagram, which `RolloutRunner` runs. Verification
mode is the closer alone: a method may read the settled state, never the hold.
"""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from diagrams.protocol.closer import HandCloser
from diagrams.protocol.hold_load import HoldLoad
from diagrams.protocol.judge import GraspJudge
from diagrams.station.config import StationConfig
from diagrams.station.station import OBJECT_INSTANCE, MakeGraspStation, object_mass
from hand_models import HandSpec
from hand_models.tactile_layout import TactileLayout
from object_models import ObjectAsset


@dataclasses.dataclass
class ProtocolSystems:
    """The protocol's systems in a builder; ``load`` and ``judge`` are None in verification mode."""

    closer: HandCloser
    load: HoldLoad | None
    judge: GraspJudge | None


def AddProtocol(builder: DiagramBuilder, station, hand: HandSpec, config: StationConfig,
                object_mass: float | None = None, verification: bool = False, world=None,
                status=None) -> ProtocolSystems:
    """Adds the closer (``closer``) between the station's hand ports and, unless
    ``verification``, the hold load (``hold_load``) and judge (``judge``) on the simulated
    world's simulation-only ports; ``object_mass`` (kg) sizes the load. ``world`` is the
    diagram that simulates the object (``object.applied_force`` in, ``object.state`` and
    ``contact_results`` out, its plant as subsystem ``plant`` or inside ``station``): by
    default the station itself; for a hardware-mode station driving ``palmgrasp hand-sim``,
    the hand-sim. ``status`` is the output port the load and judge read the closer's status
    from (default: the closer's own ``closer.status``; a sequencer that closes the hand several
    times passes only its execution's, `GraspVerification`'s ``execution.closer_status``). The
    closer's ``hand.preshape`` and the load's ``hold.direction_W`` are left for the caller to
    connect or fix."""
    closer = builder.AddNamedSystem("closer", HandCloser(hand, config.protocol,
                                                         TactileLayout.from_hand(hand).num_taxels))
    builder.Connect(station.GetOutputPort("hand.state"), closer.GetInputPort("hand.state"))
    if station.HasOutputPort("hand.tactile_pressure"):
        builder.Connect(station.GetOutputPort("hand.tactile_pressure"), closer.GetInputPort("hand.tactile_pressure"))
    builder.Connect(closer.GetOutputPort("hand.desired_state"), station.GetInputPort("hand.desired_state"))
    if verification:
        return ProtocolSystems(closer, None, None)
    if object_mass is None:
        raise ValueError("AddProtocol: the hold load needs the object's mass")
    world = station if world is None else world
    owner = world if world.HasSubsystemNamed("plant") else world.GetSubsystemByName("station")
    plant = owner.GetSubsystemByName("plant")
    object_body = plant.GetBodyByName(OBJECT_INSTANCE).index()
    load = builder.AddNamedSystem("hold_load", HoldLoad(object_body, object_mass * config.protocol.gravity))
    judge = builder.AddNamedSystem("judge", GraspJudge(object_body, config.protocol))
    status = closer.GetOutputPort("closer.status") if status is None else status
    builder.Connect(status, load.GetInputPort("closer.status"))
    builder.Connect(load.GetOutputPort("object.applied_force"), world.GetInputPort("object.applied_force"))
    builder.Connect(status, judge.GetInputPort("closer.status"))
    builder.Connect(world.GetOutputPort("object.state"), judge.GetInputPort("object.state"))
    builder.Connect(world.GetOutputPort("contact_results"), judge.GetInputPort("contact_results"))
    return ProtocolSystems(closer, load, judge)


def MakeProtocolDiagram(config: StationConfig, hand: HandSpec, asset: ObjectAsset, meshcat=None,
                        verification: bool = False, tactile: bool = True):
    """The simulated station (subsystem ``station``) under the protocol, as one diagram.

    .. pydrake_system::

        name: ProtocolDiagram
        input_ports:
        - hand.preshape
        - hold.direction_W (absent in verification mode)
        output_ports:
        - every output of the station, under its name
        - closer.status
        - grasp.outcome (absent in verification mode)
    """
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", MakeGraspStation(config, hand, asset, meshcat=meshcat,
                                                                 tactile=tactile))
    systems = AddProtocol(builder, station, hand, config, object_mass(station), verification)
    builder.ExportInput(systems.closer.GetInputPort("hand.preshape"), "hand.preshape")
    for i in range(station.num_output_ports()):
        port = station.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    builder.ExportOutput(systems.closer.GetOutputPort("closer.status"), "closer.status")
    if not verification:
        builder.ExportInput(systems.load.GetInputPort("hold.direction_W"), "hold.direction_W")
        builder.ExportOutput(systems.judge.GetOutputPort("grasp.outcome"), "grasp.outcome")
    diagram = builder.Build()
    diagram.set_name("ProtocolDiagram")
    return diagram
