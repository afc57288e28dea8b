import numpy as np
import pytest
import torch
from pydrake.math import RigidTransform, RotationMatrix

from diagrams.methods.grasp_projection import CloudDistance, GraspProjection, ProjectionConfig, cloud_projection
from diagrams.protocol.precheck import PreCheck
from hand_models import rigid_transform_to_grasp
from object_models.sdf_torch import TorchSdf


def test_cloud_distance_is_signed_by_the_nearest_normal_and_near_the_sdf_at_the_surface(can):
    points = torch.as_tensor(can.points_O, dtype=torch.float64)
    distance = CloudDistance(points, torch.as_tensor(can.normals_O, dtype=torch.float64))
    sdf = TorchSdf.from_grid(can.sdf, dtype=torch.float64)
    pick = np.random.default_rng(0).choice(len(can.points_O), 200)
    surface, normals = can.points_O[pick], can.normals_O[pick]
    inside = torch.as_tensor(surface - 0.005 * normals)[None]
    outside = torch.as_tensor(surface + 0.005 * normals)[None]
    assert (distance.query(inside) < 0).all() and (distance.query(outside) > 0).all()
    for probe in (inside, outside):  # within 1 mm but near edges (where the offset meets another face)
        error = (distance.query(probe) - sdf.query(probe)).abs()
        assert error.median() < 1e-3 and error.quantile(0.9) < 1e-3


def _penetrating_grasps(hand, can, count=6):
    """Palms pushed 1-2 cm into the can from its side, fingers open."""
    rng = np.random.default_rng(1)
    grasps = []
    radius = np.abs(can.points_O[:, 0]).max()
    for _ in range(count):
        angle = rng.uniform(-np.pi, np.pi)
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        R = RotationMatrix.MakeFromOneVector(-direction, 2)  # palm normal (z of H) towards the axis
        p = direction * (radius + 0.02 - rng.uniform(0.01, 0.02))
        grasps.append(rigid_transform_to_grasp(RigidTransform(R, p), hand.open_pose))
    return np.stack(grasps)


@pytest.mark.parametrize("distance", ["cloud", "sdf"])
def test_projection_lowers_the_precheck_penetration_and_keeps_rotations_and_limits(hand, can, distance):
    q = _penetrating_grasps(hand, can)
    if distance == "cloud":
        projection = cloud_projection(hand, can.points_O, can.normals_O, dtype=torch.float64)
    else:
        points = torch.as_tensor(can.points_O, dtype=torch.float64)
        projection = GraspProjection(hand, points, TorchSdf.from_grid(can.sdf, dtype=torch.float64))
    projected = projection(torch.as_tensor(q)).numpy()
    probe = PreCheck.of_object(hand, can)
    before, after = probe.depths(q), probe.depths(projected)
    assert np.median(before) > 0.005 and np.all(after < before) and np.median(after) < 0.005
    R = projected[:, 3:9].reshape(-1, 2, 3)
    assert np.allclose(np.linalg.norm(R, axis=-1), 1.0) and np.allclose((R[:, 0] * R[:, 1]).sum(-1), 0.0, atol=1e-9)
    assert np.all(projected[:, 9:] >= hand.lower - 1e-12) and np.all(projected[:, 9:] <= hand.upper + 1e-12)


def test_a_grasp_clear_of_the_object_stays_where_it_is(hand, can):
    far = rigid_transform_to_grasp(RigidTransform([0.0, 0.0, 0.5]), hand.open_pose)[None]
    projected = cloud_projection(hand, can.points_O, can.normals_O, dtype=torch.float64)(torch.as_tensor(far))
    assert np.allclose(projected.numpy(), far, atol=1e-9)
    unchanged = cloud_projection(hand, can.points_O, can.normals_O, ProjectionConfig(steps=0))(torch.as_tensor(far))
    assert torch.equal(unchanged, torch.as_tensor(far))
