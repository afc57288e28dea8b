"""Where a rigid object has moved to: a fresh cloud of it registered to a reference cloud.

`register` finds the rigid transform X_RS that carries a scan S (a camera's cloud of the object
now, in the camera's or a world frame) onto a reference cloud R with normals (the cloud the
object was first seen as). It is point-to-plane ICP (each step solves the linearised 6-DoF
least squares of the scan's distances to the tangent planes of their closest reference
points, over the closest ``trim`` fraction of the scan, thinned to `SCAN_POINTS`) from many
starts: the given guesses and, about each, the 60 rotations of the icosahedral group with the
scan's centroid put on the reference's. Every start takes a few coarse steps, the best few are
refined, and the one whose scan lies closest to the reference wins. The many starts find an
object that a close turned by tens of degrees; a symmetric object gives one of its equivalent
poses, which for grasping from the reference cloud is as good. Nothing here knows an object
model: both are clouds.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

COARSE_STEPS, FINE_STEPS, REFINED_STARTS = 6, 30, 4
TRIM = 0.85  # the fraction of scan points each step fits, the closest ones
INLIER_DISTANCE = 0.004  # m: a scan point this close to the reference is on it
SCAN_POINTS = 256  # the scan points the steps fit (a seeded choice); the residual and overlap use all


@dataclasses.dataclass(frozen=True)
class Registration:
    """The scan's pose in the reference's frame, X_RS (4, 4); the mean distance (m) of its
    closest ``trim`` fraction of points to the reference at it; and the fraction of scan points
    within `INLIER_DISTANCE` of the reference (the overlap)."""

    X_RS: np.ndarray
    residual: float
    overlap: float


def register(points_S: np.ndarray, points_R: np.ndarray, normals_R: np.ndarray,
             guesses_RS: list[np.ndarray] | None = None, trim: float = TRIM) -> Registration:
    """The `Registration` of scan ``points_S`` (N, 3) to the reference ``points_R`` with unit
    ``normals_R`` (M, 3); ``guesses_RS`` are 4x4 starting poses (default: the identity). See
    the module doc. A ValueError names an empty or non-finite cloud."""
    points_S = _cloud(points_S, "the scan")
    points_R, normals_R = _cloud(points_R, "the reference"), _cloud(normals_R, "the reference's normals")
    if normals_R.shape != points_R.shape:
        raise ValueError(f"register: the reference has {len(points_R)} points and {len(normals_R)} normals")
    tree = cKDTree(points_R)
    scan = points_S if len(points_S) <= SCAN_POINTS else points_S[
        np.random.default_rng(0).choice(len(points_S), SCAN_POINTS, replace=False)]
    centre_S, centre_R = scan.mean(axis=0), points_R.mean(axis=0)
    starts = []
    for guess in guesses_RS if guesses_RS is not None else [np.eye(4)]:
        guess = np.asarray(guess, dtype=float)
        starts.append(guess)
        for R in Rotation.create_group("I").as_matrix():
            X = np.eye(4)
            X[:3, :3] = R @ guess[:3, :3]
            X[:3, 3] = centre_R - X[:3, :3] @ centre_S
            starts.append(X)
    coarse = [_icp(scan, points_R, normals_R, tree, X, COARSE_STEPS, trim) for X in starts]
    best = sorted(coarse, key=lambda fit: fit[1])[:REFINED_STARTS]
    fine = [_icp(scan, points_R, normals_R, tree, X, FINE_STEPS, trim) for X, _ in best]
    X_RS = min(fine, key=lambda fit: fit[1])[0]
    residual, distance = _fit(points_S, tree, X_RS, trim)
    return Registration(X_RS, residual, float(np.mean(distance < INLIER_DISTANCE)))


def _icp(points_S, points_R, normals_R, tree, X_RS, steps: int, trim: float) -> tuple[np.ndarray, float]:
    """``steps`` point-to-plane steps from X_RS: (X_RS, the trimmed mean closest-point distance)."""
    keep = max(3, int(trim * len(points_S)))
    X_RS = X_RS.copy()
    for _ in range(steps):
        moved = points_S @ X_RS[:3, :3].T + X_RS[:3, 3]
        _, index = tree.query(moved)
        n, p = normals_R[index], points_R[index]
        plane = np.sum((moved - p) * n, axis=1)
        closest = np.argsort(np.abs(plane))[:keep]
        A = np.hstack([np.cross(moved[closest], n[closest]), n[closest]])  # d(plane)/d(rotation, translation)
        step, *_ = np.linalg.lstsq(A, -plane[closest], rcond=None)
        update = np.eye(4)
        update[:3, :3] = Rotation.from_rotvec(step[:3]).as_matrix()
        update[:3, 3] = step[3:]
        X_RS = update @ X_RS
    return X_RS, _fit(points_S, tree, X_RS, trim)[0]


def _fit(points_S, tree, X_RS, trim: float) -> tuple[float, np.ndarray]:
    """(the mean of the closest ``trim`` fraction of the distances, every distance (N,)) of the
    scan at X_RS to the reference."""
    distance, _ = tree.query(points_S @ X_RS[:3, :3].T + X_RS[:3, 3])
    return float(np.mean(np.sort(distance)[:max(3, int(trim * len(distance)))])), distance


def _cloud(values, what: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) == 0:
        raise ValueError(f"register: {what} must be a non-empty (N, 3) array, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"register: {what} has non-finite values")
    return array
