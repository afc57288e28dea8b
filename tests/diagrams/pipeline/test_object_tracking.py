"""diagrams/pipeline/object_tracking.py: between closes the palm follows the object a camera
re-observes, so a moved object is met at the planned grasp."""

import numpy as np
import pytest
import torch
from pydrake.math import RigidTransform, RollPitchYaw

from diagrams.pipeline.object_tracking import TrackedPalm
from diagrams.runs.benchmark_clouds import BenchmarkCamera
from diagrams.station.config import load_station_config
from diagrams.station.palm_mover import SimulatedPalm
from diagrams.station.station import OBJECT_INSTANCE, MakeGraspStation
from hand_models import grasp_to_rigid_transform
from object_models.sdf_torch import TorchSdf

# What a close might do to the object: turned by tens of degrees and pushed a few centimetres.
NUDGE = RigidTransform(RollPitchYaw(0.5, -0.3, 0.6), [0.03, -0.02, 0.01])


@pytest.fixture(scope="module")
def world(hand, can):
    station = MakeGraspStation(load_station_config(), hand, can)
    return station, station.CreateDefaultContext(), BenchmarkCamera(can, hand, seed=0)


def _place_after_a_nudge(world, can, q, tracked: bool, nudge: RigidTransform = NUDGE, first_cloud=None):
    """Trial 1 at q, the object nudged in the palm frame, trial 2 at q: (X_HO at trial 2, the
    palm mover). The grasps were planned on ``first_cloud`` (points, normals; default: the
    whole surface)."""
    station, context, camera = world
    simulated = SimulatedPalm(station)
    points_O, normals_O = first_cloud if first_cloud is not None else (can.points_O, can.normals_O)

    def observe(root_context):
        seen = camera.see(2, simulated.object_pose(root_context))
        return seen.points_O, seen.normals_O

    palm = TrackedPalm(simulated, observe, points_O, normals_O) if tracked else simulated
    plant = station.GetSubsystemByName("plant")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    body = plant.GetBodyByName(OBJECT_INSTANCE)
    palm.place(context, 1, q)
    plant.SetFreeBodyPose(plant_context, body, plant.GetFreeBodyPose(plant_context, body) @ nudge)
    palm.place(context, 2, q)
    return plant.GetFreeBodyPose(plant_context, body), palm


def _offset(X_HO: RigidTransform, X_HO_planned: RigidTransform) -> tuple[float, float]:
    """How far (m) and by what angle (degrees) the can's origin and axis (z of O, either way:
    the can is the same about it and end for end) are from where the grasp put them."""
    axis, planned = X_HO.rotation().col(2), X_HO_planned.rotation().col(2)
    return (float(np.linalg.norm(X_HO.translation() - X_HO_planned.translation())),
            float(np.degrees(np.arccos(min(abs(axis @ planned), 1.0)))))


def test_the_tracked_palm_meets_a_nudged_object_at_the_planned_grasp(world, can, power_grasp):
    X_HO_planned = grasp_to_rigid_transform(power_grasp)[0].inverse()
    X_HO, palm = _place_after_a_nudge(world, can, power_grasp, tracked=True)
    distance, angle = _offset(X_HO, X_HO_planned)
    assert distance < 3e-3 and angle < 2.0
    first, second = palm.tracks
    assert (first.trial, second.trial) == (1, 2) and np.isnan(first.overlap)
    assert second.lost is None and second.overlap > 0.8
    X_HO_untracked, _ = _place_after_a_nudge(world, can, power_grasp, tracked=False)
    distance, angle = _offset(X_HO_untracked, X_HO_planned)
    assert distance > 2e-2 and angle > 20.0  # without tracking, met where the nudge left it


def test_grasps_planned_on_two_views_follow_the_object_too(world, can, power_grasp):
    seen = world[2].see(2)  # what the camera saw first: the reference is partial as well
    X_HO, palm = _place_after_a_nudge(world, can, power_grasp, tracked=True,
                                      first_cloud=(seen.points_O, seen.normals_O))
    distance, angle = _offset(X_HO, grasp_to_rigid_transform(power_grasp)[0].inverse())
    assert palm.tracks[1].lost is None and distance < 5e-3 and angle < 3.0
    # The registered view joined the reference, in O: on the can's surface.
    joined = palm.points_O[len(seen.points_O):]
    assert len(joined) == len(seen.points_O)
    assert TorchSdf.from_grid(can.sdf, dtype=torch.float64).query(torch.as_tensor(joined)[None]).abs().max() < 3e-3


def test_an_object_out_of_the_cameras_sight_keeps_the_last_pose(world, can, power_grasp):
    away = RigidTransform([0.0, 0.0, 1.0])  # a metre off: out of the camera's crop
    _, palm = _place_after_a_nudge(world, can, power_grasp, tracked=True, nudge=away)
    lost = palm.tracks[1]
    assert lost.lost.startswith("camera: ") and "too few" in lost.lost
    assert np.array_equal(lost.X_VO, np.eye(4))  # the pose trial 1 met it at


@pytest.mark.parametrize("cloud, words", [
    ((np.zeros((0, 3)), np.zeros((0, 3))), "the scan must be a non-empty"),
    ((np.zeros((5, 3)), np.zeros((4, 3))), "points of shape (5, 3) and normals of shape (4, 3)"),
])
def test_a_camera_that_gives_no_usable_cloud_is_a_lost_trial_not_a_crash(world, can, power_grasp, cloud, words):
    station, context, _ = world
    simulated = SimulatedPalm(station)
    palm = TrackedPalm(simulated, lambda root: cloud, can.points_O, can.normals_O)
    palm.place(context, 1, power_grasp)
    palm.place(context, 2, power_grasp)
    assert words in palm.tracks[1].lost and simulated.drift[-1].trial == 2
