import dataclasses

import numpy as np
import pytest
import torch

from diagrams.methods.heuristic import CLEARANCE
from diagrams.methods.interface import GraspRequest, RankedGrasps
from diagrams.methods.registry import make_method, method_names
from diagrams.protocol.verifier import GraspVerifier
from diagrams.station.config import load_station_config
from hand_models import grasp_to_transform
from hand_models.palm_anchor import PALM_ANCHOR_TOWARD_FINGERS as ANCHOR_TOWARD_FINGERS


def request(hand, asset, points=None, normals=None, candidates=32, grasps=8, seed=0):
    return GraspRequest(asset.points_O if points is None else points,
                        asset.normals_O if normals is None else normals,
                        hand, candidates, grasps, np.random.default_rng(seed),
                        GraspVerifier(hand, asset, load_station_config()))


def test_unknown_method_is_named_with_the_known_ones():
    with pytest.raises(ValueError, match="grasp method 'nope': unknown .*heuristic"):
        make_method("nope")
    assert "heuristic" in method_names()


def test_heuristic_faces_the_surface_along_a_normal(hand, can):
    ranked = make_method("heuristic").propose(request(hand, can))
    assert ranked.q.shape == (8, 29)
    assert np.all(np.diff(ranked.scores) <= 0), "grasps must be ranked best first"
    X_OH, theta = grasp_to_transform(torch.from_numpy(ranked.q))
    np.testing.assert_allclose(theta.numpy(), np.tile(hand.open_pose, (8, 1)))
    z_H = X_OH[:, :3, 2].numpy()
    # The palm faces the object: its palmar normal points at an outward normal reversed,
    # so the object's SDF decreases along z_H from the palm.
    p_OH = X_OH[:, :3, 3].numpy()
    assert np.all(can.sdf.query(p_OH) > 0)
    assert np.all(can.sdf.query(p_OH + 0.02 * z_H) < can.sdf.query(p_OH))


def test_heuristic_is_reproducible_per_seed(hand, can):
    method = make_method("heuristic")
    a = method.propose(request(hand, can, seed=3)).q
    b = method.propose(request(hand, can, seed=3)).q
    c = method.propose(request(hand, can, seed=4)).q
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def _line(n):
    return np.outer(np.linspace(0, 0.1, n), [1.0, 0.0, 0.0])


@pytest.mark.parametrize("points, message", [
    (np.full((20, 3), np.nan), "points hold 60 NaN"),
    (np.zeros((10, 2)), r"points must have shape \(N, 3\)"),
    (np.zeros((0, 3)), r"points must have shape \(N, 3\) with N > 0"),
    (np.ones((5, 3)), "5 points, fewer than the 16"),
    (_line(64), "all points lie on a line"),
], ids=["nan", "shape", "empty", "too-few", "line"])
def test_bad_point_clouds_are_named(hand, can, points, message):
    with pytest.raises(ValueError, match=f"grasp request: {message}"):
        request(hand, can, points=points, normals=np.ones_like(points))


def test_zero_or_mismatched_normals_are_named(hand, can):
    normals = can.normals_O.copy()
    normals[:7] = 0.0
    with pytest.raises(ValueError, match="grasp request: 7 of 1024 normals have zero length"):
        request(hand, can, normals=normals)
    with pytest.raises(ValueError, match="grasp request: 1024 points but 10 normals"):
        request(hand, can, normals=can.normals_O[:10])


def test_budget_must_cover_the_grasps(hand, can):
    with pytest.raises(ValueError, match="num_grasps <= num_candidates"):
        request(hand, can, candidates=4, grasps=8)


def test_views_must_be_depth_views(hand, can):
    with pytest.raises(ValueError, match=r"grasp request: views must be DepthViews, got \['str'\]"):
        dataclasses.replace(request(hand, can), views=("camera0",))


def test_heuristic_at_given_anchors_places_the_palm_there(hand, can):
    anchors = np.arange(10)
    ranked = make_method("heuristic").propose_at(request(hand, can), anchors)
    X_OH, _ = grasp_to_transform(torch.from_numpy(ranked.q))
    # The palm's anchor point (a, 0, h + c along -z_H from the palm centre) sits at an anchor.
    (_, _, size), = hand.collision_primitives()[hand.palm_link]
    p_OA = (X_OH[:, :3, 3] + ANCHOR_TOWARD_FINGERS * X_OH[:, :3, 0]
            + (size[2] / 2 + CLEARANCE) * X_OH[:, :3, 2]).numpy()
    distance = np.linalg.norm(p_OA[:, None] - can.points_O[anchors][None], axis=2).min(axis=1)
    assert distance.max() < 1e-9
    with pytest.raises(ValueError, match="anchors must be a non-empty list"):
        make_method("heuristic").propose_at(request(hand, can), np.array([5000]))


def test_ranked_grasps_details_must_have_one_value_per_grasp():
    q = np.zeros((2, 29))
    with pytest.raises(ValueError, match="detail 'critic_mean' of shape \\(3,\\)"):
        RankedGrasps(q, np.zeros(2), {"critic_mean": np.zeros(3)})
    ranked = RankedGrasps(q, np.zeros(2), {"critic_mean": np.array([0.5, np.nan])})
    assert ranked.detail(0) == {"critic_mean": 0.5} and ranked.detail(1) == {"critic_mean": None}
