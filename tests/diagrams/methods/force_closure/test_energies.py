"""learned/force_closure: the analytic hand distances, the contact candidates, each energy
term at poses whose answer is known, and the config's round trip."""

import dataclasses
import json

import numpy as np
import pytest
import torch
import trimesh

from diagrams.methods.force_closure import ContactCandidates, ForceClosureConfig, GraspEnergy, HandGeometry
from diagrams.methods.force_closure.energies import force_closure_energy, joint_limit_energy, self_penetration_energy
from diagrams.methods.force_closure.hand_geometry import box_signed_distance, capsule_signed_distance
from hand_models import HandKinematics, HandSpec, transform_to_grasp
from learned.config_io import config_from_dict, config_to_dict
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary, SdfGrid
from object_models.sdf_torch import TorchSdf

RADIUS = 0.03


@pytest.fixture(scope="module")
def spec():
    return HandSpec.load()


@pytest.fixture(scope="module")
def sphere_sdf():
    return TorchSdf.from_grid(SdfGrid.from_mesh(trimesh.creation.icosphere(subdivisions=3, radius=RADIUS)))


@pytest.fixture(scope="module")
def can():
    return ObjectLibrary.default().load(DEFAULT_OBJECT_ID)


def link_poses(spec, theta, p_OH=(0.0, 0.0, 0.0)):
    X_OH = torch.eye(4)
    X_OH[:3, 3] = torch.tensor(p_OH)
    theta = torch.tensor(np.array(theta), dtype=torch.float32)
    return HandKinematics(spec, dtype=torch.float32).link_poses(X_OH[None], theta[None])


def test_box_distance_is_exact_inside_on_faces_and_at_corners():
    half = torch.tensor([0.01, 0.02, 0.03])
    p = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.015, 0.0], [0.02, 0.0, 0.0], [0.02, 0.03, 0.0], [0.01, 0.0, 0.0]])
    np.testing.assert_allclose(box_signed_distance(p, half).numpy(),
                               [-0.01, -0.005, 0.01, np.sqrt(2) * 0.01, 0.0], atol=1e-7)


def test_capsule_distance_is_exact_beside_the_axis_and_past_the_caps():
    radius, half_length = torch.tensor(0.01), torch.tensor(0.02)
    p = torch.tensor([[0.0, 0.0, 0.0], [0.03, 0.0, 0.01], [0.0, 0.0, 0.05], [0.0, 0.0, -0.025], [0.006, 0.008, 0.0]])
    np.testing.assert_allclose(capsule_signed_distance(p, radius, half_length).numpy(),
                               [-0.01, 0.02, 0.02, -0.005, 0.0], atol=1e-7)


def test_penetration_counts_points_inside_the_posed_hand(spec):
    geometry = HandGeometry(spec)
    X_OL = link_poses(spec, spec.open_pose * 0, p_OH=(0.1, 0.0, 0.0))
    index_proximal = spec.link_names.index("index_proximal")
    p_OA = X_OL[0, index_proximal, :3, 3] + 0.0225 * X_OL[0, index_proximal, :3, 0]  # on its capsule's axis
    # The palm's centre (0.0125 deep: half the palm's thickness), the capsule's axis (its radius), far away.
    p_OQ = torch.stack([torch.tensor([0.1, 0.0, 0.0]), p_OA, torch.tensor([0.5, 0.5, 0.5])])[None]
    depth = [geometry.penetration(X_OL, p_OQ[:, i:i + 1]).item() for i in range(3)]
    np.testing.assert_allclose(depth, [0.0125, 0.01, 0.0], atol=1e-6)


def test_contact_candidates_lie_on_the_palmar_surfaces(spec):
    candidates = ContactCandidates.from_hand(spec, (3, 3), (3, 2))
    phalanges = [link for link in spec.tactile_links if link != spec.palm_link]
    assert len(candidates) == 9 + 6 * len(phalanges)
    X_OL = link_poses(spec, np.zeros(spec.num_joints))
    p_OC = candidates.positions(X_OL, torch.arange(len(candidates))[None])[0]
    geometry = HandGeometry(spec)
    X_OG = geometry.primitive_poses(X_OL)[0]
    primitive = torch.tensor([geometry.link.tolist().index(link) for link in candidates.link.tolist()])
    np.testing.assert_allclose(geometry.primitive_distance(X_OG[primitive], primitive, p_OC).numpy(), 0.0, atol=1e-6)
    # Palmar side: +z of the palm frame at the zero pose, where every link frame's z is z_H.
    palm = candidates.link == 0
    np.testing.assert_allclose(p_OC[palm, 2].numpy(), 0.0125, atol=1e-7)
    assert (p_OC[~palm & (candidates.link != spec.link_names.index("thumb_proximal")), 2] > 0.003).all()


def test_force_closure_is_zero_for_antipodal_contacts_and_not_for_one_side(sphere_sdf):
    p_OC = torch.tensor([[[RADIUS, 0.0, 0.0], [-RADIUS, 0.0, 0.0]],
                         [[RADIUS, 0.0, 0.0], [RADIUS / np.sqrt(2), RADIUS / np.sqrt(2), 0.0]]])
    n_OC = sphere_sdf.normal(p_OC)
    energy = force_closure_energy(p_OC, n_OC).numpy()
    assert energy[0] < 1e-3
    assert energy[1] > 3.0  # |n_1 + n_2|^2 = 2 + 2 cos 45 deg = 3.41


def test_penetration_energy_is_positive_inside_the_object_and_zero_far_away(spec, can):
    config = ForceClosureConfig()
    energy = GraspEnergy(spec, config, TorchSdf.from_grid(can.sdf), torch.tensor(can.points_O, dtype=torch.float32))
    X_OH = torch.eye(4).repeat(2, 1, 1)
    X_OH[1, :3, 3] = torch.tensor([1.0, 0.0, 0.0])
    q = transform_to_grasp(X_OH, torch.tensor(spec.open_pose, dtype=torch.float32).repeat(2, 1))
    _, terms = energy(q, torch.zeros(2, config.num_contacts, dtype=torch.long))
    assert terms["pen"][0] > 0.1 and terms["pen"][1] == 0.0
    assert terms["dis"][1] > config.num_contacts * 0.9  # a metre away, every contact


def test_joint_limit_energy_is_zero_inside_and_the_excess_outside(spec):
    lower, upper = torch.tensor(spec.lower), torch.tensor(spec.upper)
    theta = torch.stack([(lower + upper) / 2, lower, upper.clone()])
    theta[2, 3] += 0.1
    theta[2, 5] = lower[5] - 0.2
    np.testing.assert_allclose(joint_limit_energy(theta, lower, upper).numpy(), [0.0, 0.0, 0.3], atol=1e-9)


def test_self_penetration_is_zero_open_and_positive_for_crossed_fingers(spec):
    geometry = HandGeometry(spec)
    crossed = spec.open_pose.copy()
    crossed[spec.joint_names.index("index_mcp_abd")] = -0.35  # toward the middle finger
    crossed[spec.joint_names.index("middle_mcp_abd")] = 0.35  # toward the index finger
    curled = spec.upper.copy()  # fully flexed fingers press the palm
    energy = [self_penetration_energy(geometry, link_poses(spec, theta)).item()
              for theta in (spec.open_pose, crossed, curled)]
    assert energy[0] == 0.0 and energy[1] > 0.005 and energy[2] > 0.005


def test_config_round_trips_through_json_and_rejects_unknown_keys():
    config = dataclasses.replace(ForceClosureConfig(), num_contacts=5, init_distance=(0.0, 0.02))
    text = json.dumps(config_to_dict(config))
    assert config_from_dict(ForceClosureConfig, json.loads(text), "fc", complete=True) == config
    with pytest.raises(ValueError, match=r"fc: key 'nope' is not a field of ForceClosureConfig"):
        config_from_dict(ForceClosureConfig, {"nope": 1}, "fc")
    with pytest.raises(ValueError, match="init_distance must be"):
        ForceClosureConfig(init_distance=(0.03, 0.01))
