"""Local moves of a grasp at the scale the tactile refiner moves one (paper II-D, Eq. 4:
Δq = τ·tanh(·)), so a critic can learn from the corpus what a small move does.

``STEP`` holds τ in physical units: the palm moves at most ``position_m`` along each axis of
O, turns at most ``rotation_rad`` about each axis of H, and each joint moves at most
``joint_rad``. A perturbation draws each component uniformly within its bound:
- ``joints``: the 20 joint angles only (the palm stays);
- ``pose``: the palm's position and orientation and the joints together.
Joint angles are clipped to the hand's limits, so a perturbed grasp stays executable.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from scipy.spatial.transform import Rotation

from hand_models import HandSpec
from hand_models.grasp_vector import check_grasp, grasp_to_rigid_transform, rigid_transform_to_grasp

JOINTS, POSE = "joints", "pose"
KINDS = (JOINTS, POSE)


@dataclasses.dataclass(frozen=True)
class StepBound:
    """τ of a refiner step, per kind of component (see the module doc)."""

    position_m: float = 0.01
    rotation_rad: float = 0.1
    joint_rad: float = 0.15

    def __post_init__(self):
        bad = {k: v for k, v in dataclasses.asdict(self).items() if not (np.isfinite(v) and v > 0)}
        if bad:
            raise ValueError(f"step bound: every component must be positive and finite, got {bad}")


STEP = StepBound()


def perturb(q, kind: str, hand: HandSpec, rng: np.random.Generator, bound: StepBound = STEP) -> np.ndarray:
    """A copy of grasp ``q`` (29,) moved by one draw of ``kind`` (``joints`` or ``pose``)."""
    if kind not in KINDS:
        raise ValueError(f"perturbation kind '{kind}': expected one of {list(KINDS)}")
    q = check_grasp(q).copy()
    if kind == POSE:
        X_OH, theta = grasp_to_rigid_transform(q)
        turn = RotationMatrix(Rotation.from_rotvec(rng.uniform(-bound.rotation_rad, bound.rotation_rad, 3)).as_matrix())
        X_OH = RigidTransform(X_OH.rotation() @ turn,
                              X_OH.translation() + rng.uniform(-bound.position_m, bound.position_m, 3))
        q = rigid_transform_to_grasp(X_OH, theta)
    q[9:] = np.clip(q[9:] + rng.uniform(-bound.joint_rad, bound.joint_rad, hand.num_joints), hand.lower, hand.upper)
    return q
