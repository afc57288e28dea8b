"""hand_models/kinematics.py: batched torch FK against Drake, and closing directions."""

import numpy as np
import pytest
import torch
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from hand_models import HandKinematics

FINGERS = ("thumb", "index", "middle", "ring", "little")


def _random_poses(rng, n):
    """n random X_OH (uniform rotations, translations in a 1 m cube) as 4x4 arrays."""
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    X = np.tile(np.eye(4), (n, 1, 1))
    for i, wxyz in enumerate(quats):
        X[i, :3, :3] = RotationMatrix(Quaternion(wxyz)).matrix()
    X[:, :3, 3] = rng.uniform(-0.5, 0.5, size=(n, 3))
    return X


def test_fk_matches_drake_on_1000_random_configurations(spec):
    plant = MultibodyPlant(time_step=0.002)
    (model,) = Parser(plant).AddModels(str(spec.model_path))
    plant.Finalize()  # the palm is a free body: its pose in world W plays X_OH
    context = plant.CreateDefaultContext()
    palm = plant.GetBodyByName(spec.palm_link, model)
    starts = [plant.GetJointByName(n, model).position_start() for n in spec.joint_names]
    bodies = [plant.GetBodyByName(link, model) for link in spec.link_names]

    rng = np.random.default_rng(20240611)
    n = 1000
    X_OH = _random_poses(rng, n)
    theta = rng.uniform(spec.lower, spec.upper, size=(n, spec.num_joints))

    kin = HandKinematics(spec)
    X_OL = kin.link_poses(torch.tensor(X_OH), torch.tensor(theta)).numpy()
    assert X_OL.shape == (n, len(spec.link_names), 4, 4)

    worst_p, worst_R = 0.0, 0.0
    for i in range(n):
        plant.SetFreeBodyPose(context, palm, RigidTransform(X_OH[i]))
        q = plant.GetPositions(context)
        q[starts] = theta[i]
        plant.SetPositions(context, q)
        for k, body in enumerate(bodies):
            X_drake = plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4()
            worst_p = max(worst_p, np.linalg.norm(X_drake[:3, 3] - X_OL[i, k, :3, 3]))
            dR = np.linalg.norm(X_drake[:3, :3] - X_OL[i, k, :3, :3])  # = 2√2 sin(angle/2)
            worst_R = max(worst_R, 2 * np.arcsin(min(dR / (2 * np.sqrt(2)), 1.0)))
    assert worst_p < 1e-5, f"worst position error {worst_p:.2e} m"
    assert worst_R < 1e-5, f"worst rotation error {worst_R:.2e} rad"


def _tips_H(spec, kin, theta):
    """p_HT of each digit's tip T (far end of its distal capsule), palm at H."""
    X_HL = kin.link_poses(torch.eye(4, dtype=torch.float64), torch.tensor(theta)).numpy()
    prims = spec.collision_primitives()
    tips = {}
    for f in FINGERS:
        ((_, X_LG, (radius, length)),) = prims[f"{f}_distal"]
        tips[f] = (X_HL[kin.link_index[f"{f}_distal"]] @ X_LG @ [0, 0, length / 2 + radius, 1])[:3]
    return tips


def test_each_flexion_joint_closes_toward_the_palmar_side(spec):
    kin = HandKinematics(spec)
    open_tips = _tips_H(spec, kin, spec.open_pose)
    for i, name in enumerate(spec.joint_names):
        if not spec.is_flexion[i]:
            continue
        theta = spec.open_pose.copy()
        theta[i] += 0.1 * spec.closing_direction[i]
        digit = name.split("_")[0]
        dz = _tips_H(spec, kin, theta)[digit][2] - open_tips[digit][2]
        assert dz > 1e-4, f"closing {name} moves the {digit} tip by {dz:.2e} m along +z_H"


def test_closing_the_hand_wraps_over_the_palm(spec):
    kin = HandKinematics(spec)
    closed = spec.open_pose + 0.5 * spec.is_flexion * (spec.upper - spec.open_pose)
    before, after = _tips_H(spec, kin, spec.open_pose), _tips_H(spec, kin, closed)
    half_x, half_y, half_z = 0.045, 0.0425, 0.0125
    for f in FINGERS:
        assert after[f][2] > half_z + 0.03, f  # level with the top half of a palm-held 6 cm object
    for f in FINGERS[1:]:
        assert after[f][2] > before[f][2] + 0.03 and after[f][0] < before[f][0] - 0.05, f  # curled back
    assert abs(after["thumb"][1]) < half_y and after["thumb"][1] < before["thumb"][1] - 0.05  # across
    assert abs(after["thumb"][0]) < half_x


def test_batch_shapes_dtype_and_gradients(spec):
    kin = HandKinematics(spec, dtype=torch.float32)
    theta = torch.tensor(np.tile(spec.open_pose, (2, 3, 1)), dtype=torch.float32, requires_grad=True)
    X_OH = torch.eye(4).expand(2, 3, 4, 4)
    X_OL = kin.link_poses(X_OH, theta)
    assert X_OL.shape == (2, 3, len(spec.link_names), 4, 4) and X_OL.dtype == torch.float32
    torch.testing.assert_close(X_OL[..., kin.link_index["palm"], :, :], X_OH)
    X_OL[..., :3, 3].sum().backward()
    assert torch.isfinite(theta.grad).all() and theta.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="theta: expected shape"):
        kin.link_poses(X_OH, theta[..., :19])
    with pytest.raises(ValueError, match="X_OH: expected shape"):
        kin.link_poses(X_OH[..., :3, :], theta)
