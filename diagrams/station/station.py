"""The grasp station: a welded 20-DoF hand and one free object, as a hardware interface.

``MakeGraspStation(config, hand, asset, meshcat, hardware=False)`` is the one entry point, in
the style of ``manipulation``'s ``MakeHardwareStation``: in simulation it builds the
MultibodyPlant + SceneGraph, the hand from its model file, the object from its processed
asset, the read-only tactile sensors, the cameras and optional Meshcat; with ``hardware=True``
the LCM interface to a hand and its cameras. Both export the hand's and the cameras' ports
under the same names (``<instance>.<signal>``); the protocol's systems (closer, hold load,
judge) live outside (`diagrams.protocol.diagram`).

Frames: the hand's palm frame H is welded at the world origin (X_WH = I); a grasp q places
the object at X_WO = X_OH^-1. The plant's gravity field is zero: the hand base is fixed and
its joints are position-controlled, and the object's weight is the hold load, an applied
force on ``object.applied_force`` (protocol v1, phase 4).
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    Convex,
    Mesh,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    RoleAssign,
)
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from diagrams.station.cameras import AddStationCameras
from diagrams.station.config import ContactMaterial, SimHandDriver, StationConfig, check_station_config
from diagrams.systems.body_pose import BodyPoseSelector
from diagrams.systems.contact_wrenches import LinkContactWrenches
from diagrams.systems.tactile_sensor import TactileSensor
from hand_models import HandSpec
from hand_models.tactile_layout import TactileLayout
from object_models import ObjectAsset

HAND_INSTANCE = "hand"
OBJECT_INSTANCE = "object"
OBJECT_COLOR = np.array([0.85, 0.55, 0.25, 1.0])


def MakeGraspStation(config: StationConfig, hand: HandSpec, asset: ObjectAsset | None = None, meshcat=None,
                     hardware: bool = False, tactile: bool = True, lcm=None):
    """Builds the station diagram: the simulated hand and object, or (``hardware=True``) the
    LCM interface to a hand and its cameras (`diagrams.station.hardware`), with the same hand
    and camera ports.

    .. pydrake_system::

        name: GraspStation
        input_ports:
        - hand.desired_state
        - object.applied_force (simulation only)
        output_ports:
        - hand.state
        - hand.tactile
        - hand.tactile_pressure
        - hand.contact_wrenches
        - hand.fault (hardware only)
        - object.pose (simulation only)
        - object.state (simulation only)
        - contact_results (simulation only)
        - body_poses (simulation only)
        - query_object (simulation only)
        - <camera>.depth_image (per configured camera)
        - <camera>.point_cloud (per configured camera)

    ``hand.desired_state`` is [theta_desired, theta_dot_desired] (40) in the hand model's
    joint order, tracked by the plant's PD actuators (on hardware: the positions are sent).
    ``hand.state`` is [theta, theta_dot] (40). ``hand.tactile`` is a `TactileReading` of the
    read-only sensors and ``hand.tactile_pressure`` its 424 taxel pressures (N/cm^2) as a
    vector, for logging and publishing; ``hand.contact_wrenches`` is the net contact wrench
    on each of the 16 tactile links (`LinkContactWrenches`, 96). Nothing in the station
    consumes the tactile ports, so the physics is the same with or without them
    (``tactile=False`` leaves them out). ``object.applied_force`` takes spatial forces on the
    object (the protocol's hold load); ``object.pose`` is X_WO and ``object.state`` its
    free-body state. Each camera of ``config.cameras`` adds ``<name>.depth_image`` and
    ``<name>.point_cloud`` (in W; `diagrams.station.cameras`; on hardware from the camera's
    images over LCM, `diagrams.station.camera_lcm`). The simulated station's
    subsystems are named ``plant``, ``scene_graph``, ``contact_wrenches``, ``tactile_sensor``
    and, with Meshcat, ``meshcat_visualizer``.
    ``lcm`` (hardware only) is the LCM interface to use instead of the config's bus.
    """
    check_station_config(config)
    if hardware:
        from diagrams.station.hardware import MakeHandHardwareInterface
        return MakeHandHardwareInterface(config, hand, lcm=lcm)
    if not isinstance(config.hand_driver, SimHandDriver):
        raise ValueError(f"station config: hand_driver {type(config.hand_driver).__name__} drives a hand over "
                         f"LCM; build the station with hardware=True (or use a !SimHandDriver)")
    if asset is None:
        raise ValueError("MakeGraspStation: a simulated station needs the object's asset")
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(config.plant, builder)
    hand_instance = _add_hand(plant, hand)
    object_body = _add_object(plant, asset, config, rendered=bool(config.cameras))
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    if config.cameras:
        AddStationCameras(builder, scene_graph, config.cameras)
    _check_joint_order(plant, hand_instance, hand)
    _set_hand_contact(plant, scene_graph, hand_instance, config.contact)

    object_pose = builder.AddNamedSystem("object_pose", BodyPoseSelector(object_body.index()))
    builder.Connect(plant.get_body_poses_output_port(), object_pose.get_input_port())
    tactile_bodies = [plant.GetBodyByName(link, hand_instance).index() for link in hand.tactile_links]
    wrenches = builder.AddNamedSystem("contact_wrenches", LinkContactWrenches(tactile_bodies))
    builder.Connect(plant.get_contact_results_output_port(), wrenches.GetInputPort("contact_results"))
    builder.Connect(plant.get_body_poses_output_port(), wrenches.GetInputPort("body_poses"))
    if tactile:
        sensor = builder.AddNamedSystem("tactile_sensor", TactileSensor(
            hand, TactileLayout.from_hand(hand), asset.sdf, tactile_bodies, config.tactile, object_id=asset.id))
        builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
        builder.Connect(object_pose.get_output_port(), sensor.GetInputPort("object.pose"))
        builder.ExportOutput(sensor.GetOutputPort("hand.tactile"), "hand.tactile")
        builder.ExportOutput(sensor.GetOutputPort("hand.tactile_pressure"), "hand.tactile_pressure")

    builder.ExportInput(plant.get_desired_state_input_port(hand_instance), "hand.desired_state")
    builder.ExportInput(plant.get_applied_spatial_force_input_port(), "object.applied_force")
    builder.ExportOutput(plant.get_state_output_port(hand_instance), "hand.state")
    builder.ExportOutput(wrenches.get_output_port(), "hand.contact_wrenches")
    builder.ExportOutput(object_pose.get_output_port(), "object.pose")
    builder.ExportOutput(plant.get_state_output_port(plant.GetModelInstanceByName(OBJECT_INSTANCE)),
                         "object.state")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                                    MeshcatVisualizerParams(prefix="station"))
        visualizer.set_name("meshcat_visualizer")
    diagram = builder.Build()
    diagram.set_name("GraspStation")
    return diagram


def object_mass(station) -> float:
    """The mass (kg) of the object in a simulated station (the asset's, or the stress
    configuration's ``object_mass``)."""
    return station.GetSubsystemByName("plant").GetBodyByName(OBJECT_INSTANCE).default_mass()


def _add_hand(plant, hand: HandSpec):
    (instance,) = Parser(plant).AddModels(str(hand.model_path))
    plant.RenameModelInstance(instance, HAND_INSTANCE)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(hand.palm_link, instance), RigidTransform())
    return instance


def _contact_properties(config: ContactMaterial, properties: ProximityProperties | None = None):
    """Proximity properties with the configured contact material."""
    properties = ProximityProperties() if properties is None else ProximityProperties(properties)
    properties.UpdateProperty("material", "coulomb_friction", CoulombFriction(config.friction, config.friction))
    properties.UpdateProperty("material", "point_contact_stiffness", config.point_contact_stiffness)
    properties.UpdateProperty("material", "hunt_crossley_dissipation", config.hunt_crossley_dissipation)
    return properties


def _add_object(plant, asset: ObjectAsset, config: StationConfig, rendered: bool):
    """The free object: its convex pieces for contact, its mesh to see (with normals when
    ``rendered`` by cameras); the asset's mass and inertia, or those of ``config.object_mass``
    (the asset's inertia scaled to that mass)."""
    instance = plant.AddModelInstance(OBJECT_INSTANCE)
    mass = asset.mass if config.object_mass is None else config.object_mass.mass(asset.volume)
    I_OOo_O = np.asarray(asset.I_OOo_O) * (mass / asset.mass)
    inertia = RotationalInertia(*I_OOo_O[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])
    body = plant.AddRigidBody(OBJECT_INSTANCE, instance,
                              SpatialInertia.MakeFromCentralInertia(mass, np.zeros(3), inertia))
    properties = _contact_properties(config.contact)
    for k, piece in enumerate(asset.convex_piece_paths):
        plant.RegisterCollisionGeometry(body, RigidTransform(), Convex(str(piece)), f"piece_{k:03d}", properties)
    mesh = asset.mesh_with_normals_path() if rendered else asset.mesh_path
    plant.RegisterVisualGeometry(body, RigidTransform(), Mesh(str(mesh)), "visual", OBJECT_COLOR)
    return body


def _check_joint_order(plant, instance, hand: HandSpec) -> None:
    """The plant's state and actuation for the hand must follow the hand model's joint order."""
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(instance) if plant.get_joint(i).num_positions() == 1]
    by_position = [j.name() for j in sorted(joints, key=lambda j: j.position_start())]
    actuators = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices(instance)]
    expected = list(hand.joint_names)
    for what, order in (("state", by_position), ("actuator", actuators)):
        if order != expected:
            raise ValueError(f"hand model '{hand.model_path}': the plant's {what} order {order} "
                             f"differs from the hand model's joint order {expected}")


def _set_hand_contact(plant, scene_graph, instance, config: ContactMaterial) -> None:
    """Gives every hand collision geometry the configured contact material."""
    inspector = scene_graph.model_inspector()
    for body_index in plant.GetBodyIndices(instance):
        for geometry_id in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
            properties = _contact_properties(config, inspector.GetProximityProperties(geometry_id))
            scene_graph.AssignRole(plant.get_source_id(), geometry_id, properties, RoleAssign.kReplace)


def SetGraspInitialState(station, station_context, X_OH: RigidTransform, theta: np.ndarray) -> None:
    """Sets a simulated station's plant to a grasp's initial state: the hand's joints at theta
    (at rest) and the object at X_WO = X_OH^-1 (at rest). Simulation only."""
    plant = station.GetSubsystemByName("plant")
    plant_context = station.GetMutableSubsystemContext(plant, station_context)
    plant.SetPositions(plant_context, plant.GetModelInstanceByName(HAND_INSTANCE), theta)
    plant.SetVelocities(plant_context, plant.GetModelInstanceByName(HAND_INSTANCE), np.zeros(len(theta)))
    object_body = plant.GetBodyByName(OBJECT_INSTANCE)
    plant.SetFreeBodyPose(plant_context, object_body, X_OH.inverse())
    plant.SetFreeBodySpatialVelocity(plant_context, object_body, SpatialVelocity.Zero())


def DeepestPenetration(station, station_context) -> float:
    """The deepest hand-object penetration (m) in a simulated station's current state, 0 when
    nothing overlaps (the protocol's pre-check, phase 1)."""
    query = station.GetOutputPort("query_object").Eval(station_context)
    return max((pair.depth for pair in query.ComputePointPairPenetration()), default=0.0)
