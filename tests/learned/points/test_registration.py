"""learned/points/registration.py: a fresh, partial cloud of a moved object is registered to the
cloud it was first seen as."""

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from learned.points.registration import register


def _l_shape() -> trimesh.Trimesh:
    """Two boxes in an L with no rotational symmetry."""
    long = trimesh.creation.box([0.10, 0.04, 0.03])
    post = trimesh.creation.box([0.02, 0.025, 0.06], transform=trimesh.transformations.translation_matrix(
        [0.04, 0.0075, 0.045]))
    return trimesh.util.concatenate([long, post])


def _cloud(mesh: trimesh.Trimesh, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(points), np.asarray(mesh.face_normals[faces])


def _motion(degrees: float, translation) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = Rotation.from_rotvec(np.radians(degrees) * np.array([0.3, -0.5, 0.8]) / np.linalg.norm(
        [0.3, -0.5, 0.8])).as_matrix()
    X[:3, 3] = translation
    return X


@pytest.mark.parametrize("degrees", [20.0, 70.0, 150.0])
def test_a_moved_partial_scan_is_found_where_it_moved(degrees):
    mesh = _l_shape()
    points_R, normals_R = _cloud(mesh, 1024, seed=0)
    points, normals = _cloud(mesh, 3000, seed=1)  # other samples of the same surface
    seen = normals @ np.array([1.0, 0.3, 0.5]) > 0  # the side a camera sees
    X_SR = _motion(degrees, [0.06, -0.03, 0.02])  # the object moved: a scan point is X_SR applied to it
    scan = points[seen] @ X_SR[:3, :3].T + X_SR[:3, 3]
    fit = register(scan, points_R, normals_R)
    error = fit.X_RS @ X_SR
    angle = np.degrees(Rotation.from_matrix(error[:3, :3]).magnitude())
    assert np.linalg.norm(error[:3, 3]) < 2e-3 and angle < 2.0
    assert fit.overlap > 0.9 and fit.residual < 2e-3


def test_a_scan_of_another_shape_barely_overlaps():
    points_R, normals_R = _cloud(_l_shape(), 1024, seed=0)
    sphere, _ = _cloud(trimesh.creation.icosphere(radius=0.05), 800, seed=1)
    assert register(sphere, points_R, normals_R).overlap < 0.5


@pytest.mark.parametrize("scan, normals, words", [
    (np.zeros((0, 3)), None, "the scan must be a non-empty"),
    (np.full((5, 3), np.nan), None, "the scan has non-finite"),
    (np.zeros((5, 3)), np.zeros((4, 3)), "10 points and 4 normals"),
])
def test_bad_clouds_are_named(scan, normals, words):
    points_R = np.random.default_rng(0).normal(size=(10, 3))
    with pytest.raises(ValueError, match=words):
        register(scan, points_R, points_R if normals is None else normals)
