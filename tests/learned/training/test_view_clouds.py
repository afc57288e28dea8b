"""Training clouds from camera views: in the cloud frame K behind the views' centroids, with the
grasps moved into K and only those whose palm anchor the view saw; the draws between the whole
surface and the views."""

import numpy as np
import pytest

from learned.datasets.view_shards import ViewShard
from learned.points.free_space import behind_view
from learned.training.view_clouds import drawn_cloud, nearest_points, view_clouds, whole_cloud


def _hemisphere(direction, count, rng):
    """``count`` points of the half of a 5 cm ball at O that faces ``direction``, and their normals."""
    normals = rng.normal(size=(4 * count, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals = normals[normals @ direction > 0][:count]
    return 0.05 * normals, normals


@pytest.fixture
def ball_views():
    """Two views of a 5 cm ball at O, from +x and from -x, 256 points each."""
    rng = np.random.default_rng(0)
    directions = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    seen = [_hemisphere(d, 256, rng) for d in directions]
    points, normals = np.stack([p for p, _ in seen]), np.stack([n for _, n in seen])
    arrays = {"points_O": points, "normals_O": normals, "p_OC": 0.5 * directions, "p_OS": points.mean(axis=1),
              "shadow_depth": np.array([0.1, 0.1]), "directions_O": directions, "raw_points": np.array([900, 900])}
    return ViewShard({"object_id": "procedural/sphere_00", "build_id": "x"}, arrays)


def _scores(points_K):
    return np.linalg.norm(points_K, axis=1)  # any function of the cloud in K


def test_a_view_cloud_lies_in_k_behind_its_centroid_with_the_grasps_it_saw(ball_views):
    p_OA = np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0], [0.0, 0.0, -0.08]])  # at +x, -x, and off the ball
    one, two = view_clouds(ball_views, p_OA, _scores, offset=0.25, seen_radius=0.01)
    assert len(one) == 2 and len(two) == 1
    from_x = one[0]
    a = ball_views.arrays
    np.testing.assert_allclose(from_x.p_OK, behind_view(a["p_OS"][[0]], a["p_OC"][[0]], [0.1], 0.25)[0])
    assert from_x.p_OK[0] < a["p_OS"][0][0]  # behind the seen side's centroid, away from the camera
    np.testing.assert_allclose(from_x.points_K + from_x.p_OK, a["points_O"][0])
    np.testing.assert_allclose(from_x.scores, _scores(from_x.points_K))
    assert from_x.rows.tolist() == [0]  # the -x anchor is on the side the +x camera never saw
    assert np.linalg.norm(from_x.points_K[from_x.anchors[0]] + from_x.p_OK - p_OA[0]) <= 0.01
    assert one[1].rows.tolist() == [1]
    fused = two[0]
    assert fused.rows.tolist() == [0, 1] and len(fused.points_K) == 512
    np.testing.assert_allclose(fused.p_OK, (from_x.p_OK + one[1].p_OK) / 2)


def test_a_view_that_saw_no_anchor_gives_no_cloud(ball_views):
    unseen = np.array([[0.0, 0.0, -0.08]])
    assert view_clouds(ball_views, unseen, _scores, offset=0.25, seen_radius=0.01) == ((), ())


def test_draws_take_views_at_their_fraction_and_an_object_without_views_draws_no_numbers(ball_views):
    p_OA = np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]])
    whole = whole_cloud(ball_views.arrays["points_O"].reshape(-1, 3), ball_views.arrays["normals_O"].reshape(-1, 3),
                        np.zeros(512), p_OA)
    assert whole.rows.tolist() == [0, 1] and not whole.p_OK.any()
    assert whole.anchors.tolist() == nearest_points(whole.points_K, p_OA)[0].tolist()
    views = view_clouds(ball_views, p_OA, _scores, offset=0.25, seen_radius=0.01)
    rng = np.random.default_rng(0)
    draws = [drawn_cloud(whole, views, 0.5, rng) for _ in range(2000)]
    from_views = np.mean([d is not whole for d in draws])
    assert 0.45 < from_views < 0.55
    fused = np.mean([d is views[1][0] for d in draws])
    assert 0.2 < fused < 0.3  # one view or two at even odds
    rng, untouched = np.random.default_rng(1), np.random.default_rng(1)
    assert all(drawn_cloud(whole, ((), ()), 0.5, rng) is whole for _ in range(10))
    assert rng.random() == untouched.random()
