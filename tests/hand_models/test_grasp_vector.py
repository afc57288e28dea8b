"""hand_models/grasp_vector.py: the 29-D grasp vector and its 6-D rotation."""

import re

import numpy as np
import pytest
import torch
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from hand_models import (
    GRASP_DIM,
    check_grasp,
    grasp_to_rigid_transform,
    grasp_to_transform,
    matrix_to_rotation_6d,
    rigid_transform_to_grasp,
    rotation_6d_to_matrix,
    transform_to_grasp,
)


def _random_grasps(rng, n):
    q = np.empty((n, GRASP_DIM))
    for i in range(n):
        wxyz = rng.normal(size=4)
        R = RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))).matrix()
        q[i] = np.concatenate([rng.uniform(-1, 1, 3), R[:, 0], R[:, 1], rng.uniform(-1, 1, 20)])
    return q


def test_drake_round_trip_is_exact():
    rng = np.random.default_rng(7)
    for q in _random_grasps(rng, 200):
        X_OH, theta = grasp_to_rigid_transform(q)
        assert isinstance(X_OH, RigidTransform)
        np.testing.assert_allclose(rigid_transform_to_grasp(X_OH, theta), q, rtol=0, atol=1e-12)


def test_torch_round_trip_matches_drake():
    rng = np.random.default_rng(8)
    q = _random_grasps(rng, 50)
    X_OH, theta = grasp_to_transform(torch.tensor(q))
    assert X_OH.shape == (50, 4, 4) and theta.shape == (50, 20)
    torch.testing.assert_close(transform_to_grasp(X_OH, theta), torch.tensor(q), rtol=0, atol=1e-12)
    for i in range(50):
        X_drake, _ = grasp_to_rigid_transform(q[i])
        np.testing.assert_allclose(X_OH[i].numpy(), X_drake.GetAsMatrix4(), atol=1e-12)


def test_gram_schmidt_gives_proper_rotations_and_is_continuous():
    rng = np.random.default_rng(9)
    r = torch.tensor(rng.normal(size=(500, 6)))  # not orthonormal
    R = rotation_6d_to_matrix(r)
    eye = torch.eye(3, dtype=torch.float64).expand(500, 3, 3)
    torch.testing.assert_close(R.transpose(-1, -2) @ R, eye, atol=1e-12, rtol=0)
    torch.testing.assert_close(torch.linalg.det(R), torch.ones(500, dtype=torch.float64), atol=1e-12, rtol=0)
    # The first column keeps r[0:3]'s direction; the second stays in span(r[0:3], r[3:6]).
    torch.testing.assert_close(R[:, :, 0], torch.nn.functional.normalize(r[:, :3], dim=-1))
    assert (torch.linalg.cross(r[:, :3], r[:, 3:]) * R[:, :, 2]).sum(-1).min() > 0
    # Continuity: at a valid rotation, a perturbation of r of size 1e-6 moves R by O(1e-6).
    r0 = torch.tensor(_random_grasps(rng, 500)[:, 3:9])
    delta = torch.nn.functional.normalize(torch.tensor(rng.normal(size=(500, 6))), dim=-1) * 1e-6
    dR = rotation_6d_to_matrix(r0 + delta) - rotation_6d_to_matrix(r0)
    assert dR.flatten(1).norm(dim=1).max() < 3e-6
    torch.testing.assert_close(matrix_to_rotation_6d(R), torch.cat([R[:, :, 0], R[:, :, 1]], -1))


@pytest.mark.parametrize(
    "q, message",
    [
        (np.zeros(28), "grasp vector: expected 29 values, got 28"),
        (np.zeros((29, 1)), "grasp vector: expected 29 values, got shape (29, 1)"),
        (np.r_[np.nan, np.ones(28)], "grasp vector: non-finite values at indices [0]"),
        (np.r_[0, 0, 0, 1, 0, 0, 0, 1, 0, np.full(20, np.inf)], "non-finite values at indices [9, 10"),
        (np.r_[0, 0, 0, 1, 0, 0, 2, 1e-9, 0, np.zeros(20)], "near-parallel"),
        (np.r_[0, 0, 0, 0, 0, 0, 0, 1, 0, np.zeros(20)], "is zero"),
    ],
)
def test_check_grasp_errors(q, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        grasp_to_rigid_transform(q)
    with pytest.raises(ValueError):
        check_grasp(q)


def test_torch_shape_errors():
    with pytest.raises(ValueError, match="expected last dimension 29"):
        grasp_to_transform(torch.zeros(3, 28))
    with pytest.raises(ValueError, match="expected last dimension 6"):
        rotation_6d_to_matrix(torch.zeros(5))
