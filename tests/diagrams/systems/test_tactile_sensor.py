"""diagrams/tactile_sensor.py (and tactile_field.py, tactile_figure.py): the skin model against
an analytic sphere, exact zeros beyond the skin, the LeafSystem in a small Drake diagram,
batches, config and errors, and the Fig. 6 style PNG."""

import numpy as np
import pytest
import torch
import trimesh
from matplotlib.image import imread
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from diagrams.figures.tactile import render_tactile_png
from diagrams.systems.body_pose import BodyPoseSelector
from diagrams.systems.skin_field import TactileConfig, pressure_from_poses, tactile_from_poses
from diagrams.systems.tactile_sensor import TactileSensor
from hand_models.tactile_layout import TactileLayout
from learned.tactile.reading import TactileReading
from object_models import SdfGrid
from object_models.sdf_torch import TorchSdf

RADIUS = 0.03


@pytest.fixture(scope="module")
def layout(hand) -> TactileLayout:
    return TactileLayout.from_hand(hand)


@pytest.fixture(scope="module")
def sphere_grid() -> SdfGrid:
    return SdfGrid.from_mesh(trimesh.creation.icosphere(subdivisions=4, radius=RADIUS))


@pytest.fixture(scope="module")
def station(hand, layout, sphere_grid):
    """The hand (palm welded at the world origin) and a free sphere body, with the sensor."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.002)
    (model,) = Parser(plant).AddModels(str(hand.model_path))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(hand.palm_link, model))
    sphere = plant.AddRigidBody("sphere", plant.AddModelInstance("object"),
                                SpatialInertia.SolidSphereWithMass(0.1, RADIUS))
    plant.Finalize()
    links = [plant.GetBodyByName(name, model) for name in layout.link_names]
    sensor = builder.AddNamedSystem("tactile", TactileSensor(hand, layout, sphere_grid, [b.index() for b in links]))
    pose = builder.AddSystem(BodyPoseSelector(sphere.index()))
    builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_poses_output_port(), pose.get_input_port())
    builder.Connect(pose.get_output_port(), sensor.GetInputPort("object.pose"))
    diagram = builder.Build()
    return diagram, plant, model, sensor, sphere, links, layout


def _read(station, p_WO, theta=None):
    """The reading with the sphere's centre at p_WO, and every taxel's position in W."""
    diagram, plant, model, sensor, sphere, links, layout = station
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if theta is not None:
        plant.SetPositions(plant_context, model, theta)
    plant.SetFreeBodyPose(plant_context, sphere, RigidTransform(p_WO))
    reading = sensor.GetOutputPort("hand.tactile").Eval(sensor.GetMyContextFromRoot(context))
    X_WL = np.stack([plant.EvalBodyPoseInWorld(plant_context, b).GetAsMatrix4() for b in links])[layout.link_row]
    p_WT = np.einsum("tij,tj->ti", X_WL[:, :3, :3], layout.p_LT) + X_WL[:, :3, 3]
    return reading, p_WT


def test_sphere_pressed_into_the_palm_reads_the_skin_model(station, hand, sphere_grid):
    config = TactileConfig()
    p_WO = np.array([0.0, 0.0, 0.0125 + RADIUS - 0.002])  # 2 mm into the palm's inner face
    reading, p_WT = _read(station, p_WO)
    assert isinstance(reading, TactileReading) and reading.link_names == hand.tactile_links
    assert reading.pressure.shape == (424,) and reading.n_O.shape == (424, 3)
    assert reading.pressure_grids[0].shape == (8, 8) and reading.normal_grids[5].shape == (6, 4, 3)

    phi_exact = np.linalg.norm(p_WT - p_WO, axis=1) - RADIUS  # the analytic sphere
    expected = config.stiffness * np.maximum(0.0, config.skin_thickness - phi_exact)
    pressed = phi_exact < config.skin_thickness - 3e-4
    assert pressed.sum() >= 4 and pressed[64:].sum() == 0  # palm taxels only
    # The grid SDF of the icosphere is within 0.25 mm of the sphere here.
    np.testing.assert_allclose(reading.pressure[pressed], expected[pressed], atol=config.stiffness * 2.5e-4)
    assert reading.pressure.max() > 2.0  # 2 N/cm^2 at contact, more with compression
    # Exactly the model on the grid SDF, and exactly zero beyond the skin.
    phi_grid = sphere_grid.query(p_WT - p_WO)
    np.testing.assert_allclose(reading.pressure, config.stiffness * np.maximum(0.0, config.skin_thickness - phi_grid),
                               atol=1e-9)
    far = phi_exact > config.skin_thickness + 5e-4
    assert far.sum() > 300 and (reading.pressure[far] == 0.0).all()
    # Normals: the sphere's outward normal at the pressed taxels, in O.
    radial = (p_WT - p_WO)[pressed] / np.linalg.norm(p_WT - p_WO, axis=1)[pressed, None]
    assert (np.einsum("ti,ti->t", reading.n_O[pressed], radial) > np.cos(np.radians(3))).all()


def test_sphere_far_from_the_hand_reads_exactly_zero(station):
    reading, _ = _read(station, [0.0, 0.0, 0.0125 + RADIUS + 0.0021])
    assert (reading.pressure == 0.0).all()
    reading, _ = _read(station, [0.5, 0.5, 0.5])  # outside the grid: the conservative distance
    assert (reading.pressure == 0.0).all()


def test_fingertip_pressed_reads_on_its_own_link(station, hand):
    # Straight fingers along +x_H; the sphere 1 mm into the index distal's palmar side.
    reading, _ = _read(station, [0.135, 0.0315, 0.01 + RADIUS - 0.001], theta=np.zeros(hand.num_joints))
    touched = [name for name, grid in zip(reading.link_names, reading.pressure_grids) if grid.max() > 0]
    assert touched == ["index_distal"]


def test_batched_field_equals_single_reads(layout, sphere_grid):
    rng = np.random.default_rng(0)
    X_OL = np.tile(np.eye(4), (3, 16, 1, 1))
    X_OL[:, :, :3, 3] = rng.uniform(-0.04, 0.04, (3, 16, 3))
    sdf = TorchSdf.from_grid(sphere_grid, dtype=torch.float64)
    pressure, n_O = tactile_from_poses(layout, sdf, torch.tensor(X_OL))
    assert pressure.shape == (3, 424) and n_O.shape == (3, 424, 3)
    assert (pressure > 0).any() and (pressure == 0).any()
    for b in range(3):
        single, n_single = tactile_from_poses(layout, sdf, torch.tensor(X_OL[b:b + 1]))
        np.testing.assert_allclose(single[0].numpy(), pressure[b].numpy(), atol=1e-12)
        np.testing.assert_allclose(n_single[0].numpy(), n_O[b].numpy(), atol=1e-12)
    with pytest.raises(ValueError, match=r"X_OL: expected shape \(B, 16, 4, 4\)"):
        tactile_from_poses(layout, sdf, torch.tensor(X_OL[:, :15]))


def test_config_loads_from_yaml_and_is_checked():
    config = yaml_load_typed(schema=TactileConfig, data="skin_thickness: 0.003\nstiffness: 500.0\n",
                             defaults=TactileConfig())
    assert (config.skin_thickness, config.stiffness, config.device) == (0.003, 500.0, "cpu")
    with pytest.raises(ValueError, match="TactileConfig.stiffness: must be > 0"):
        TactileConfig(stiffness=0.0).check()


def test_sensor_errors_name_the_problem(hand, layout, sphere_grid):
    indices = list(range(1, 17))
    with pytest.raises(ValueError, match="object 'ycb/011_banana': has no SDF grid"):
        TactileSensor(hand, layout, None, indices, object_id="ycb/011_banana")
    with pytest.raises(ValueError, match="body_indices has 15 entries, expected one per tactile link"):
        TactileSensor(hand, layout, sphere_grid, indices[:15])
    sensor = TactileSensor(hand, layout, sphere_grid, indices)
    assert [sensor.get_output_port(i).get_name() for i in range(sensor.num_output_ports())] == [
        "hand.tactile", "hand.tactile_pressure"]
    assert [sensor.get_input_port(i).get_name() for i in range(2)] == ["body_poses", "object.pose"]


def test_render_tactile_png(tmp_path, station, layout):
    readings = [_read(station, [x, 0.0, 0.0125 + RADIUS - 0.001])[0] for x in (0.0, 0.03)]
    path = render_tactile_png(tmp_path / "tactile.png", layout, readings, ["centre", "distal"])
    image = imread(path)
    assert image.shape[0] > 300 and image.shape[1] > 600 and image[..., :3].std() > 0.05
    with pytest.raises(ValueError, match="2 readings but 1 titles"):
        render_tactile_png(tmp_path / "x.png", layout, readings, ["one"])


def test_pressure_alone_equals_the_readings_pressure(layout, sphere_grid):
    sdf = TorchSdf.from_grid(sphere_grid, dtype=torch.float64)
    rng = np.random.default_rng(3)
    X_OL = np.tile(np.eye(4), (5, len(layout.links), 1, 1))
    X_OL[..., :3, 3] = rng.uniform(-0.03, 0.03, size=(5, len(layout.links), 3))
    X_OL = torch.tensor(X_OL)
    pressure, _ = tactile_from_poses(layout, sdf, X_OL)
    alone = pressure_from_poses(layout, sdf, X_OL)
    assert pressure.max() > 0 and torch.equal(alone, pressure)
    # The station's path: numpy poses on the grid itself, the same values to rounding.
    on_grid = pressure_from_poses(layout, sphere_grid, X_OL.numpy())
    assert isinstance(on_grid, np.ndarray) and on_grid.shape == (5, len(layout.p_LT))
    np.testing.assert_allclose(on_grid, pressure.numpy(), rtol=0, atol=1e-12)


def test_the_pressure_port_equals_the_readings_pressure(station):
    diagram, plant, _, sensor, sphere, _, _ = station
    context = diagram.CreateDefaultContext()
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context), sphere,
                          RigidTransform([0.0, 0.0, 0.0125 + RADIUS - 0.002]))
    sensor_context = sensor.GetMyContextFromRoot(context)
    reading = sensor.GetOutputPort("hand.tactile").Eval(sensor_context)
    pressure = sensor.GetOutputPort("hand.tactile_pressure").Eval(sensor_context)
    assert pressure.max() > 2.0
    np.testing.assert_allclose(pressure, reading.pressure, rtol=0, atol=1e-12)
