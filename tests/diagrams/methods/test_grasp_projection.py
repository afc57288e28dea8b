import numpy as np
import pytest
import torch
from pydrake.math import RigidTransform, RotationMatrix

from diagrams.methods.completed_cloud import completed_cloud
from diagrams.methods.grasp_projection import (
    COMPLETION_ALLOWANCE,
    STAND_IN_MARGIN,
    WINDING_NEAR,
    CloudDistance,
    CloudPreCheck,
    CompletedDistance,
    GraspProjection,
    ProjectionConfig,
    ViewAwareDistance,
    WindingDistance,
    cloud_projection,
)
from diagrams.protocol.precheck import PreCheck
from diagrams.station.config import ProtocolConfig
from hand_models import rigid_transform_to_grasp
from learned.completion.model import shipped_completion
from learned.points.free_space import FreeSpace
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


def _bowl_cloud(radius=0.07, wall=0.005, count=1500):
    """A thin hemispherical bowl's cloud (opening up, centred at O): the outer and inner surfaces
    and the rim's annulus, sampled by area, with outward normals, and the bowl's inside test."""
    rng = np.random.default_rng(0)
    inner = radius - wall
    areas = np.array([2 * np.pi * radius**2, 2 * np.pi * inner**2, np.pi * (radius**2 - inner**2)])
    counts = rng.multinomial(count, areas / areas.sum())
    points, normals = [], []
    for r, sign, n in ((radius, 1.0, counts[0]), (inner, -1.0, counts[1])):
        u = rng.normal(size=(n, 3))
        u[:, 2] = -np.abs(u[:, 2])
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        points.append(r * u)
        normals.append(sign * u)
    angle = rng.uniform(0, 2 * np.pi, counts[2])
    rho = np.sqrt(rng.uniform(inner**2, radius**2, counts[2]))
    points.append(np.stack([rho * np.cos(angle), rho * np.sin(angle), np.zeros_like(rho)], 1))
    normals.append(np.tile([0.0, 0.0, 1.0], (counts[2], 1)))

    def inside(p):
        norm = np.linalg.norm(p, axis=-1)
        return (norm >= inner) & (norm <= radius) & (p[..., 2] <= 0)

    return np.concatenate(points), np.concatenate(normals), inside


def test_the_winding_number_signs_the_cloud_distance_beside_a_thin_bowls_rim():
    """Around a bowl with a 5 mm wall, at points farther than `WINDING_NEAR` from its cloud (all
    of them outside): the nearest point's tangent plane calls some of them inside, about the rim
    (whose annulus faces up); the winding number a tenth as many or fewer; the distance is the same."""
    points, normals, inside = _bowl_cloud()
    cloud = [torch.as_tensor(a, dtype=torch.float64) for a in (points, normals)]
    queries = np.random.default_rng(1).uniform([-0.12, -0.12, -0.1], [0.12, 0.12, 0.05], (20000, 3))
    phi = CloudDistance(*cloud).query(torch.as_tensor(queries)[None])[0].numpy()
    winding = WindingDistance(*cloud).query(torch.as_tensor(queries)[None])[0].numpy()
    far = np.abs(phi) > WINDING_NEAR
    assert far.sum() > 15000 and not inside(queries[far]).any()  # a 5 mm wall holds no point 1 cm from it
    tangent_wrong, winding_wrong = queries[far & (phi < 0)], queries[far & (winding < 0)]
    assert len(tangent_wrong) > 50 and len(winding_wrong) <= len(tangent_wrong) / 10
    from_the_rim = np.hypot(np.linalg.norm(tangent_wrong[:, :2], axis=1) - 0.0675, tangent_wrong[:, 2])
    assert np.median(from_the_rim) < 0.05
    assert np.allclose(np.abs(winding), np.abs(phi))


def test_the_winding_number_keeps_the_inside_of_a_solid_inside(can):
    """On the can's whole cloud the winding sign agrees with the SDF's at the points 1-3 cm
    from the surface, inside and out."""
    cloud = [torch.as_tensor(a, dtype=torch.float64) for a in (can.points_O, can.normals_O)]
    sdf = TorchSdf.from_grid(can.sdf, dtype=torch.float64)
    lo, hi = can.points_O.min(0) - 0.03, can.points_O.max(0) + 0.03
    queries = torch.as_tensor(np.random.default_rng(2).uniform(lo, hi, (5000, 3)))[None]
    truth = sdf.query(queries)[0]
    probe = queries[0][(truth.abs() > 0.01) & (truth.abs() < 0.03)][None]
    assert (sdf.query(probe) < 0).sum() > 100
    assert torch.equal(WindingDistance(*cloud).query(probe) < 0, sdf.query(probe) < 0)


def _palms_at_the_side(hand, can, angles, depths):
    """Palms facing the can's axis from its side at ``angles`` (about z of O), pushed ``depths``
    (m) into it (0: the palm box touching it), fingers open."""
    radius = np.abs(can.points_O[:, 0]).max()
    grasps = []
    for angle, depth in zip(angles, depths):
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        R = RotationMatrix.MakeFromOneVector(-direction, 2)  # palm normal (z of H) towards the axis
        grasps.append(rigid_transform_to_grasp(RigidTransform(R, direction * (radius + 0.02 - depth)), hand.open_pose))
    return np.stack(grasps)


def _penetrating_grasps(hand, can, count=6):
    """Palms pushed 1-2 cm into the can from its side, fingers open."""
    rng = np.random.default_rng(1)
    return _palms_at_the_side(hand, can, rng.uniform(-np.pi, np.pi, count), rng.uniform(0.01, 0.02, count))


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


def test_the_cloud_stand_in_passes_a_grasp_by_the_protocols_bound_less_its_margin(hand, can):
    """Palms pushed ever deeper into the can (the stand-in 2.5-6 mm deep): those between 2 and
    5 mm pass the protocol's bound but not the stand-in's."""
    protocol = ProtocolConfig()
    q = _palms_at_the_side(hand, can, np.zeros(8), np.linspace(0.01, 0.0135, 8))
    precheck = CloudPreCheck.of_cloud(hand, can.points_O, can.normals_O, protocol)
    depths = precheck.depths(q)
    between = (depths > protocol.max_penetration - STAND_IN_MARGIN) & (depths <= protocol.max_penetration)
    assert between.sum() >= 3 and (depths > 0.005).any()
    assert np.array_equal(precheck.passes(q), depths <= protocol.max_penetration - STAND_IN_MARGIN)
    assert protocol.max_penetration == 0.005  # the protocol itself is untouched


def test_the_cameras_free_space_corrects_the_unseen_side_of_one_view(hand, can, can_seen_from_one_side):
    """Palms touching the can all round it (the pre-check's true depth 0), seen from +x: the
    cloud's tangent planes alone call palms on the unseen side (-x) over 10 cm deep, since every
    point behind the seen surface is "inside"; the stand-in (the winding sign) and the view's
    free space put them within 2 cm of the truth everywhere. Projecting palms pushed 1.5 cm in
    leaves them more than 1 cm deep in the true can with the cloud alone, and within the
    protocol's 5 mm with the free space."""
    view = can_seen_from_one_side
    angles = np.linspace(-np.pi, np.pi, 9)[:-1]
    touching, pushed = (_palms_at_the_side(hand, can, angles, np.full(8, depth)) for depth in (0.0, 0.015))
    truth = PreCheck.of_object(hand, can)
    assert truth.depths(touching).max() < 1e-3 and truth.depths(pushed).min() > 0.0075
    tangent = CloudPreCheck(cloud_projection(hand, view.points_O, view.normals_O), ProtocolConfig()).depths(touching)
    alone = CloudPreCheck.of_cloud(hand, view.points_O, view.normals_O, ProtocolConfig()).depths(touching)
    seeing = CloudPreCheck.of_cloud(hand, view.points_O, view.normals_O, ProtocolConfig(), view.views).depths(touching)
    assert tangent[np.cos(angles) < -0.9].min() > 0.1
    assert alone.max() < 0.02 and seeing.max() < 0.02
    for views in ((), view.views):
        projection = cloud_projection(hand, view.points_O, view.normals_O, dtype=torch.float64, views=views)
        projected = truth.depths(projection(torch.as_tensor(pushed)).numpy())
        assert projected.max() > 0.01 if not views else projected.max() < 0.005


def test_the_contact_coverage_counts_the_spheres_that_wrap_the_object(hand, can, power_grasp):
    """The power grasp with its fingers part-closed round the can (still clear of it) brings
    spheres within the gap, where the open hand at the same pose and the hand half a metre
    away bring none."""
    precheck = CloudPreCheck.of_cloud(hand, can.points_O, can.normals_O, ProtocolConfig())
    wrapped = power_grasp.copy()
    wrapped[9:] = np.clip(hand.open_pose + 0.3 * np.asarray(hand.closing_direction), hand.lower, hand.upper)
    far = rigid_transform_to_grasp(RigidTransform([0.0, 0.0, 0.5]), hand.open_pose)
    grasps = np.stack([power_grasp, wrapped, far])
    assert precheck.coverage(grasps).tolist()[::2] == [0, 0] and precheck.coverage(grasps)[1] >= 5
    assert precheck.depths(wrapped)[0] == 0.0


@pytest.mark.parametrize("seen", [False, True])
def test_one_pass_gives_the_stand_ins_depths_and_coverage(hand, can, can_seen_from_one_side, power_grasp, seen):
    """`depths_and_coverage` poses the hand once and gives what `depths` and `coverage` give
    apart: grasps round the can, part-closed, pushed into it and far off."""
    view = can_seen_from_one_side
    points, normals, views = (view.points_O, view.normals_O, view.views) if seen else (can.points_O, can.normals_O, ())
    precheck = CloudPreCheck.of_cloud(hand, points, normals, ProtocolConfig(), views)
    wrapped, pushed = power_grasp.copy(), power_grasp.copy()
    wrapped[9:] = np.clip(hand.open_pose + 0.3 * np.asarray(hand.closing_direction), hand.lower, hand.upper)
    pushed[:3] = 0.0  # the palm at the can's centre
    grasps = np.stack([power_grasp, wrapped, pushed, rigid_transform_to_grasp(RigidTransform([0.0, 0.0, 0.5]),
                                                                              hand.open_pose)])
    depths, coverage = precheck.depths_and_coverage(grasps)
    np.testing.assert_array_equal(depths, precheck.depths(grasps))
    np.testing.assert_array_equal(coverage, precheck.coverage(grasps))
    assert depths[2] > depths[0] and coverage[1] > 0 and coverage[3] == 0


def test_the_learned_completion_places_the_unseen_back_of_one_view(can, can_seen_from_one_side):
    """Points round the half of the can that the camera on +x never saw, 5 mm or more from its
    surface: the shipped completion tells those inside from those outside as the true can
    does far more often than the view's free space, which calls everything beyond the shadow
    free and the whole shadow occupied."""
    view = can_seen_from_one_side
    points, normals = (torch.as_tensor(a, dtype=torch.float32) for a in (view.points_O, view.normals_O))
    rng = np.random.default_rng(0)
    queries = can.points_O[rng.integers(len(can.points_O), size=3000)] + rng.normal(0.0, 0.015, (3000, 3))
    queries = queries[queries[:, 0] < -0.01]
    truth = can.sdf.query(queries)
    far = np.abs(truth) > 0.005
    p = torch.as_tensor(queries[far], dtype=torch.float32)[None]
    agree = {}
    for name, distance in (("completion", CompletedDistance(shipped_completion(), points, normals, view.views)),
                           ("free space", ViewAwareDistance(CloudDistance(points, normals), FreeSpace(view.views)))):
        agree[name] = np.mean((distance.query(p)[0].numpy() > 0) == (truth[far] > 0))
    assert far.sum() > 500
    assert agree["completion"] > 0.92 and agree["completion"] > agree["free space"] + 0.08, agree


def test_the_stand_in_from_views_also_reads_the_completion_less_its_allowance(hand, can, can_seen_from_one_side):
    """Palms touching the can all round it and pushed 1.5 cm in, seen from +x: the stand-in's
    depth is the larger of the free-space stand-in's and the completion's less
    `COMPLETION_ALLOWANCE`. The completion alone passes every touching palm, on the unseen side
    too, and puts each pushed palm deeper than the touching one at its side."""
    view = can_seen_from_one_side
    angles = np.linspace(-np.pi, np.pi, 9)[:-1]
    touching, pushed = (_palms_at_the_side(hand, can, angles, np.full(8, depth)) for depth in (0.0, 0.015))
    completed = CloudPreCheck.of_cloud(hand, view.points_O, view.normals_O, ProtocolConfig(), view.views)
    free_only = CloudPreCheck.of_cloud(hand, view.points_O, view.normals_O, ProtocolConfig(), view.views,
                                       completion_allowance=None)
    assert free_only.completion is None and CloudPreCheck.of_cloud(hand, can.points_O, can.normals_O,
                                                                   ProtocolConfig()).completion is None
    grasps = np.concatenate([touching, pushed])
    completion = completed.completion.deepest(torch.as_tensor(grasps, dtype=torch.float32)).double().numpy()
    np.testing.assert_allclose(completed.depths(grasps), np.maximum(free_only.depths(grasps),
                                                                    completion - COMPLETION_ALLOWANCE), atol=1e-7)
    bound = completed.protocol.max_penetration
    assert np.all(completion[:8] - COMPLETION_ALLOWANCE <= bound) and np.all(completion[8:] > completion[:8])


def test_the_completed_cloud_of_one_view_covers_the_unseen_back(can, can_seen_from_one_side):
    """The can seen from +x, completed (`completed_cloud`): as many points as the view, the view's
    own kept where they are, the back the camera never saw filled in near the true surface with
    outward normals, so the whole can's cloud lies far nearer the completed cloud than the view."""
    view = can_seen_from_one_side
    points, normals = completed_cloud(view.points_O, view.normals_O, view.views)
    assert points.shape == normals.shape == view.points_O.shape
    seen = torch.cdist(torch.as_tensor(points), torch.as_tensor(view.points_O)).amin(-1).numpy() < 1e-9
    back = ~seen
    assert 0.25 < back.mean() < 0.75 and np.all(points[back, 0] < can.points_O[:, 0].max())
    assert np.median(np.abs(can.sdf.query(points[back]))) < 0.005
    nearest = torch.cdist(torch.as_tensor(points[back]), torch.as_tensor(can.points_O)).argmin(-1).numpy()
    assert np.mean((normals[back] * can.normals_O[nearest]).sum(-1) > 0.5) > 0.9

    def reach(cloud):  # mean distance from each of the whole can's points to the cloud
        return torch.cdist(torch.as_tensor(can.points_O), torch.as_tensor(cloud)).amin(-1).mean().item()
    assert reach(points) < 0.4 * reach(view.points_O), (reach(points), reach(view.points_O))
    with pytest.raises(ValueError, match="needs the cameras' views"):
        completed_cloud(can.points_O, can.normals_O, ())
