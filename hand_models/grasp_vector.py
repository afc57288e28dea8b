"""The 29-D grasp vector q = (p_OH (3), r (6), θ (20)).

O is the object (or world) frame, H the palm frame. r = [R_OH[:, 0], R_OH[:, 1]], the first
two columns of R_OH; any r with non-parallel halves maps to a rotation by Gram-Schmidt
(Zhou et al., "On the Continuity of Rotation Representations in Neural Networks", 2019).
θ are the joint angles in `HandSpec.joint_names` order.
"""

from __future__ import annotations

import numpy as np
import torch
from pydrake.math import RigidTransform, RotationMatrix

from hand_models.spec import NUM_JOINTS

GRASP_DIM = 3 + 6 + NUM_JOINTS
_MIN_SIN = 1e-6  # smallest |sin| of the angle between r's halves that check_grasp accepts


def rotation_6d_to_matrix(r: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) rotation whose first two columns are Gram-Schmidt of r's halves."""
    if r.shape[-1] != 6:
        raise ValueError(f"rotation 6d: expected last dimension 6, got shape {tuple(r.shape)}")
    a1, a2 = r[..., :3], r[..., 3:]
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


def matrix_to_rotation_6d(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): the first two columns of R, concatenated."""
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"rotation matrix: expected shape (..., 3, 3), got {tuple(R.shape)}")
    return torch.cat([R[..., :, 0], R[..., :, 1]], dim=-1)


def frames_facing(normals_O: torch.Tensor, roll: torch.Tensor) -> torch.Tensor:
    """Rotations R_OH (..., 3, 3) whose z axis is -n for normals n (..., 3) (any length) and
    whose x axis is rolled by ``roll`` (...,) about it, from a fixed direction across n."""
    z = -torch.nn.functional.normalize(normals_O, dim=-1)
    e_x, e_y = z.new_tensor([1.0, 0.0, 0.0]), z.new_tensor([0.0, 1.0, 0.0])
    helper = torch.where(z[..., :1].abs() < 0.9, e_x, e_y)
    x0 = torch.nn.functional.normalize(torch.linalg.cross(helper, z, dim=-1), dim=-1)
    y0 = torch.linalg.cross(z, x0, dim=-1)
    x = torch.cos(roll)[..., None] * x0 + torch.sin(roll)[..., None] * y0
    return torch.stack([x, torch.linalg.cross(z, x, dim=-1), z], dim=-1)


def grasp_to_transform(q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 29) -> (X_OH (..., 4, 4), θ (..., 20))."""
    if q.shape[-1] != GRASP_DIM:
        raise ValueError(f"grasp vector: expected last dimension {GRASP_DIM}, got shape {tuple(q.shape)}")
    R_OH = rotation_6d_to_matrix(q[..., 3:9])
    p_OH = q[..., :3, None]
    bottom = torch.zeros(*q.shape[:-1], 1, 4, dtype=q.dtype, device=q.device)
    bottom[..., 0, 3] = 1
    X_OH = torch.cat([torch.cat([R_OH, p_OH], dim=-1), bottom], dim=-2)
    return X_OH, q[..., 9:]


def transform_to_grasp(X_OH: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """(X_OH (..., 4, 4), θ (..., 20)) -> q (..., 29)."""
    if X_OH.shape[-2:] != (4, 4):
        raise ValueError(f"X_OH: expected shape (..., 4, 4), got {tuple(X_OH.shape)}")
    if theta.shape[-1] != NUM_JOINTS:
        raise ValueError(f"theta: expected last dimension {NUM_JOINTS}, got shape {tuple(theta.shape)}")
    return torch.cat([X_OH[..., :3, 3], matrix_to_rotation_6d(X_OH[..., :3, :3]), theta], dim=-1)


def check_grasp(q) -> np.ndarray:
    """Returns q as a float array (29,), or raises ValueError if it has the wrong length,
    non-finite values, or rotation halves that are zero or (near-)parallel."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 1 or q.size != GRASP_DIM:
        got = q.size if q.ndim == 1 else f"shape {q.shape}"
        raise ValueError(f"grasp vector: expected {GRASP_DIM} values, got {got}")
    bad = np.flatnonzero(~np.isfinite(q))
    if bad.size:
        raise ValueError(f"grasp vector: non-finite values at indices {bad.tolist()}")
    a1, a2 = q[3:6], q[6:9]
    n1, n2 = np.linalg.norm(a1), np.linalg.norm(a2)
    if n1 == 0 or n2 == 0:
        raise ValueError("grasp vector: a rotation column r[0:3] or r[3:6] is zero")
    sin = np.linalg.norm(np.cross(a1, a2)) / (n1 * n2)
    if sin < _MIN_SIN:
        raise ValueError(f"grasp vector: rotation columns r[0:3] and r[3:6] are near-parallel (sin {sin:.1e})")
    return q


def grasp_to_rigid_transform(q) -> tuple[RigidTransform, np.ndarray]:
    """q (29,) -> (X_OH as a Drake RigidTransform, θ (20,)); validates q with check_grasp."""
    q = check_grasp(q)
    b1 = q[3:6] / np.linalg.norm(q[3:6])
    a2 = q[6:9] - b1.dot(q[6:9]) * b1
    b2 = a2 / np.linalg.norm(a2)
    R_OH = np.column_stack([b1, b2, np.cross(b1, b2)])
    return RigidTransform(RotationMatrix(R_OH), q[:3]), q[9:].copy()


def rigid_transform_to_grasp(X_OH: RigidTransform, theta) -> np.ndarray:
    """(X_OH, θ (20,)) -> q (29,)."""
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (NUM_JOINTS,):
        raise ValueError(f"theta: expected shape ({NUM_JOINTS},), got {theta.shape}")
    R = X_OH.rotation().matrix()
    return np.concatenate([X_OH.translation(), R[:, 0], R[:, 1], theta])


def moved_grasps(q_K: np.ndarray, p_FK: np.ndarray) -> np.ndarray:
    """Grasps q_K (..., 29) in a frame K as grasps in F, where K is F shifted to ``p_FK`` (3,)
    with the same axes: their palm positions moved by ``p_FK`` (-p_FK for the way back)."""
    q_F = np.array(q_K, dtype=float)
    q_F[..., :3] += p_FK
    return q_F
