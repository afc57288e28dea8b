import dataclasses

import numpy as np
import pytest
import torch
from pydrake.lcm import DrakeLcmParams
from pydrake.math import RigidTransform, RollPitchYaw

from diagrams.station.cameras import capture_views, cloud_frame, object_pose_for_view
from diagrams.station.config import LcmHandDriver, load_station_config, protocol_label, station_config_from_yaml
from diagrams.station.station import MakeGraspStation
from learned.points.free_space import SURFACE_TOLERANCE, DepthView, FreeSpace
from object_models.sdf_torch import TorchSdf

CAMERA_STATION = "diagrams/station/camera_station.yaml"


@pytest.fixture(scope="module")
def camera_config():
    return load_station_config(CAMERA_STATION)


@pytest.fixture(scope="module")
def camera_station(camera_config, hand, can):
    station = MakeGraspStation(camera_config, hand, can, tactile=False)
    return station, station.CreateDefaultContext()


def test_the_camera_station_is_protocol_v1_with_camera_ports(camera_config, camera_station):
    assert protocol_label(camera_config) == ("v1", {})
    station, _ = camera_station
    names = [station.get_output_port(i).get_name() for i in range(station.num_output_ports())]
    assert "camera0.depth_image" in names and "camera0.point_cloud" in names


@pytest.mark.parametrize("direction", [[1.0, 0.0, 0.0], [0.3, -0.5, 0.8], [0.0, 0.0, -1.0]])
def test_object_pose_for_view_puts_the_camera_on_the_direction(direction):
    X_WC = RigidTransform(RollPitchYaw(0.3, -0.2, 1.0), [0.1, -0.4, 0.7])
    X_WO = object_pose_for_view(X_WC, direction, 0.5)
    p_OC = (X_WO.inverse() @ X_WC).translation()
    assert np.allclose(p_OC, 0.5 * np.asarray(direction) / np.linalg.norm(direction), atol=1e-12)
    p_CO = (X_WC.inverse() @ X_WO).translation()  # O on the optical axis (+z of C)
    assert np.allclose(p_CO, [0.0, 0.0, 0.5], atol=1e-12)


def test_a_view_gives_surface_points_of_the_seen_side_with_outward_normals(camera_config, camera_station, can):
    station, context = camera_station
    direction = np.array([1.0, 0.2, 0.4]) / np.linalg.norm([1.0, 0.2, 0.4])
    view = capture_views(station, context, camera_config.cameras, direction[None], 0.5, 0.25)
    assert view.points_O.shape == (1024, 3) and view.raw_points > 2000 and view.seconds > 0
    sdf = TorchSdf.from_grid(can.sdf, dtype=torch.float64)
    points = torch.as_tensor(view.points_O)[None]
    assert sdf.query(points).abs().max() < 2e-3  # on the surface
    agree = (sdf.normal(points)[0].numpy() * view.normals_O).sum(axis=1)
    assert np.mean(agree > 0.7) > 0.9  # outward, as estimated and flipped toward the camera
    assert np.mean(view.points_O @ direction > 0) > 0.9  # the side facing the camera
    both = capture_views(station, context, camera_config.cameras, np.stack([direction, -direction]), 0.5, 0.25)
    assert np.mean(both.points_O @ direction > 0) < 0.75 and both.raw_points > view.raw_points


def test_cloud_frame_is_the_centroid_with_the_clouds_axes():
    points = np.random.default_rng(0).normal(size=(50, 3)) + [1.0, 2.0, 3.0]
    X_FK = cloud_frame(points)
    assert np.allclose(X_FK.translation(), points.mean(axis=0)) and np.allclose(X_FK.rotation().matrix(), np.eye(3))


def test_cameras_are_checked(camera_config, hand):
    text = open(CAMERA_STATION).read()
    with pytest.raises(ValueError, match="depth is off"):
        station_config_from_yaml(text.replace("depth: true", "depth: false"), "cams.yaml")
    with pytest.raises(ValueError, match="posed in the world frame"):
        station_config_from_yaml(text.replace("base_frame: world", "base_frame: hand::palm"), "cams.yaml")
    with pytest.raises(ValueError, match="share a name"):
        station_config_from_yaml(text + text[text.index("- name"):], "cams.yaml")
    other_bus = dataclasses.replace(camera_config, hand_driver=LcmHandDriver(lcm_bus="hand"),
                                    lcm_buses={**camera_config.lcm_buses, "hand": DrakeLcmParams()})
    with pytest.raises(ValueError, match="camera 'camera0': lcm_bus 'default'; over LCM the cameras' images come "
                                         "on the hand driver's bus 'hand'"):
        MakeGraspStation(other_bus, hand, hardware=True)


def test_a_views_depth_image_is_the_free_space_of_its_cloud(camera_config, camera_station, can):
    """The rendered view's points lie on its observed surface; 1 cm behind them along the camera's
    rays is occupied, 1 cm in front free; the view rendered back from the cloud and viewpoint
    alone (`DepthView.from_cloud`) says the same of 95% of points around the can."""
    station, context = camera_station
    direction = np.array([0.3, -1.0, 0.5]) / np.linalg.norm([0.3, -1.0, 0.5])
    cloud = capture_views(station, context, camera_config.cameras, direction[None], 0.5, 0.25)
    (view,) = cloud.views
    p_OC = view.X_FC[:3, 3]
    assert np.allclose(p_OC, 0.5 * direction, atol=1e-9)
    rays = (cloud.points_O - p_OC) / np.linalg.norm(cloud.points_O - p_OC, axis=1, keepdims=True)

    def occupied(points, views=cloud.views):
        return FreeSpace(views, torch.float64).occupied_depth(torch.as_tensor(points)[None])[0].numpy()

    assert np.median(occupied(cloud.points_O)) == 0.0
    behind, in_front = occupied(cloud.points_O + 0.01 * rays), occupied(cloud.points_O - 0.01 * rays)
    assert np.mean(np.abs(behind - (0.01 - SURFACE_TOLERANCE) * np.abs(rays @ view.X_FC[:3, 2])) < 2e-3) > 0.8
    assert np.mean(in_front == 0.0) > 0.95
    around = np.random.default_rng(0).uniform(-0.08, 0.08, (2000, 3))
    rendered_back = (DepthView.from_cloud(cloud.points_O, p_OC),)
    assert np.mean((occupied(around) > 0) == (occupied(around, rendered_back) > 0)) > 0.95
    assert view.shadow_depth == pytest.approx(0.065, abs=0.01)  # the can's diameter
