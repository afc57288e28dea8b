"""The palmhand as data: model file + sidecar (`HandSpec`), batched torch forward
kinematics (`HandKinematics`) and the 29-D grasp vector."""

from hand_models.grasp_vector import (
    GRASP_DIM,
    check_grasp,
    frames_facing,
    grasp_to_rigid_transform,
    grasp_to_transform,
    matrix_to_rotation_6d,
    moved_grasps,
    rigid_transform_to_grasp,
    rotation_6d_to_matrix,
    transform_to_grasp,
)
from hand_models.kinematics import HandKinematics
from hand_models.spec import NUM_JOINTS, NUM_TACTILE, HandSpec, JointSpec

__all__ = [
    "GRASP_DIM",
    "NUM_JOINTS",
    "NUM_TACTILE",
    "HandKinematics",
    "HandSpec",
    "JointSpec",
    "check_grasp",
    "frames_facing",
    "grasp_to_rigid_transform",
    "grasp_to_transform",
    "matrix_to_rotation_6d",
    "moved_grasps",
    "rigid_transform_to_grasp",
    "rotation_6d_to_matrix",
    "transform_to_grasp",
]
