"""hand_models/spec.py: HandSpec against the URDF as Drake parses it, and sidecar errors."""

import re

import numpy as np
import pytest
import torch
import yaml
from pydrake.multibody.tree import SpatialInertia

from hand_models import HandKinematics, HandSpec
from hand_models.spec import DEFAULT_YAML

FINGERS = ("thumb", "index", "middle", "ring", "little")


def test_drake_actuators_match_spec(spec, welded_plant):
    plant = welded_plant
    assert plant.num_positions() == 20
    assert plant.num_actuators() == 20
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    assert [a.joint().name() for a in actuators] == list(spec.joint_names)
    assert [a.name() for a in actuators] == [f"{n}_actuator" for n in spec.joint_names]
    for a, kp, kd, effort, lo, hi, vel in zip(
        actuators, spec.kp, spec.kd, spec.effort_limits, spec.lower, spec.upper, spec.velocity_limits
    ):
        joint = a.joint()
        assert a.has_controller(), a.name()
        assert a.get_controller_gains().p == kp and a.get_controller_gains().d == kd
        assert a.effort_limit() == effort
        assert joint.position_lower_limits()[0] == lo and joint.position_upper_limits()[0] == hi
        assert joint.velocity_upper_limits()[0] == vel and joint.velocity_lower_limits()[0] == -vel
        assert joint.default_damping() == 0.02


def test_drake_links_and_tree_match_spec(spec, welded_plant):
    plant = welded_plant
    model = plant.GetModelInstanceByName(spec.name)
    bodies = {plant.get_body(i).name() for i in plant.GetBodyIndices(model)}
    assert bodies == set(spec.link_names)
    for j in spec.joints:
        joint = plant.GetJointByName(j.name, model)
        assert (joint.parent_body().name(), joint.child_body().name()) == (j.parent, j.child)
        assert spec.parent_of(j.child) == j.parent
    assert spec.parent_of("palm") is None
    assert set(spec.tactile_links) <= set(spec.link_names) and len(spec.tactile_links) == 16


def test_flexion_is_closing_and_abduction_is_not(spec):
    for name, c, flex in zip(spec.joint_names, spec.closing_direction, spec.is_flexion):
        assert flex == (c != 0)
        assert (c == 0) == name.endswith("_abd"), name
    assert spec.check_theta(spec.open_pose) == []


def test_capsule_inertias_match_drake_formula(spec, welded_plant):
    for link, prims in spec.collision_primitives().items():
        capsules = [p for p in prims if p[0] == "capsule"]
        if not capsules:
            continue
        ((_, X_LG, (radius, length)),) = capsules
        body = welded_plant.GetBodyByName(link)
        M_LLo = body.default_spatial_inertia()
        p_LoLcm = M_LLo.get_com()
        np.testing.assert_allclose(p_LoLcm, X_LG[:3, 3], atol=1e-9, err_msg=link)
        I_Lcm = M_LLo.Shift(p_LoLcm).CalcRotationalInertia().CopyToFullMatrix3()
        expected = SpatialInertia.SolidCapsuleWithMass(body.default_mass(), radius, length, X_LG[:3, 2])
        I_expected = expected.CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(I_Lcm, I_expected, rtol=0.03, atol=1e-12, err_msg=link)
        assert 0.02 <= body.default_mass() <= 0.05, link


def _segment_points(X_HL, X_LG, length, n=64):
    """Points on a capsule's axis segment (G's z from -length/2 to length/2), in H."""
    t = np.linspace(-length / 2, length / 2, n)
    p_GQ = np.stack([np.zeros(n), np.zeros(n), t, np.ones(n)])
    return (X_HL @ X_LG @ p_GQ)[:3].T


def _box_distance(p_HQ, half):
    """Distance from points (in H) to the palm box centred at H's origin (0 inside)."""
    return np.linalg.norm(np.maximum(np.abs(p_HQ) - half, 0.0), axis=1)


def test_open_pose_is_clear_of_the_palm(spec):
    kin = HandKinematics(spec)
    X_HL = kin.link_poses(torch.eye(4, dtype=torch.float64), torch.tensor(spec.open_pose)).numpy()
    prims = spec.collision_primitives()
    ((kind, X_LG, size),) = prims[spec.palm_link]
    assert kind == "box" and np.allclose(X_LG, np.eye(4))
    half = np.array(size) / 2
    for link in spec.link_names:
        for kind, X_LG, (radius, length) in (p for p in prims[link] if p[0] == "capsule"):
            p_HQ = _segment_points(X_HL[kin.link_index[link]], X_LG, length)
            assert _box_distance(p_HQ, half).min() > radius, link


def test_collision_primitives(spec):
    prims = spec.collision_primitives()
    assert prims["palm"][0][0] == "box" and prims["palm"][0][2] == pytest.approx((0.09, 0.085, 0.025))
    capsules = {link: p for link, ps in prims.items() for p in ps if p[0] == "capsule"}
    assert sorted(capsules) == sorted(f"{f}_{k}" for f in FINGERS for k in ("proximal", "middle", "distal"))
    for link, (_, X_LG, (radius, length)) in capsules.items():
        np.testing.assert_allclose(X_LG[:3, 2], [1, 0, 0], atol=1e-12, err_msg=link)  # along +x
        assert X_LG[0, 3] == pytest.approx(length / 2 + radius), link  # spans [0, link length]
        assert 0.009 <= radius <= 0.011, link
    assert all(prims[f"{f}_knuckle"] == [] for f in FINGERS)


def test_theta_from_mapping_and_check_theta(spec):
    mapping = dict(zip(spec.joint_names, spec.open_pose))
    np.testing.assert_array_equal(spec.theta_from_mapping(mapping), spec.open_pose)
    with pytest.raises(ValueError, match=r"missing joints \['little_dip'\]"):
        spec.theta_from_mapping({k: v for k, v in mapping.items() if k != "little_dip"})
    theta = spec.open_pose.copy()
    theta[spec.joint_names.index("index_pip")] = spec.upper[spec.joint_names.index("index_pip")] + 0.01
    theta[spec.joint_names.index("thumb_ip")] = np.nan
    assert spec.check_theta(theta) == ["thumb_ip", "index_pip"]
    with pytest.raises(ValueError, match=r"theta: expected shape \(20,\)"):
        spec.check_theta(theta[:19])


def _write_yaml(tmp_path, edit):
    cfg = yaml.safe_load(DEFAULT_YAML.read_text())
    cfg["model_file"] = str(DEFAULT_YAML.with_name(cfg["model_file"]))
    edit(cfg)
    path = tmp_path / "hand.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda c: c["open_pose"].update(index_twist=0.0), "open_pose: unknown joints ['index_twist']"),
        (lambda c: c["closing_direction"].pop("ring_dip"), "closing_direction: missing joints ['ring_dip']"),
        (lambda c: c["closing_direction"].update(ring_dip=2), "bad for ['ring_dip']"),
        (lambda c: c["open_pose"].update(index_pip=3.0), "open_pose outside the joint limits for ['index_pip']"),
        (lambda c: c["tactile_links"].append("wrist"), "tactile_links names unknown links ['wrist']"),
        (lambda c: c["tactile_links"].pop(), "expected 16 tactile_links, got 15"),
        (lambda c: c.update(palm_link="index_distal"), "is not the root link 'palm'"),
        (lambda c: c.update(colour="red"), "unknown keys ['colour']"),
    ],
)
def test_bad_yaml_raises_naming_the_problem(tmp_path, edit, message):
    path = _write_yaml(tmp_path, edit)
    with pytest.raises(ValueError, match=re.escape(message)):
        HandSpec.load(path)


def test_load_from_explicit_yaml_equals_default(tmp_path, spec):
    other = HandSpec.load(_write_yaml(tmp_path, lambda c: None))
    assert other.joint_names == spec.joint_names and other.model_path == spec.model_path
