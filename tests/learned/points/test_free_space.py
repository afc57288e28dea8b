import numpy as np
import pytest
import torch

from learned.points.free_space import SURFACE_TOLERANCE, DepthView, FreeSpace, seen_centre, shadow_depth_of

RADIUS = 0.05  # m, a ball seen from above


def _front_of_ball(viewpoint: np.ndarray, count: int = 4000) -> np.ndarray:
    """Points of the half of a ball (radius RADIUS at the origin) that faces ``viewpoint``."""
    directions = np.random.default_rng(0).normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return RADIUS * directions[directions @ viewpoint > 0]


@pytest.fixture(scope="module")
def view_from_above() -> DepthView:
    viewpoint = np.array([0.0, 0.0, 0.5])
    return DepthView.from_cloud(_front_of_ball(viewpoint), viewpoint)


def _occupied(views, points, radius=0.0) -> np.ndarray:
    p = torch.as_tensor(np.asarray(points, float))[None]
    return FreeSpace(tuple(views), torch.float64).occupied_depth(p, radius)[0].numpy()


def test_the_shadow_behind_the_seen_surface_is_occupied_and_space_in_front_and_beside_it_free(view_from_above):
    assert view_from_above.shadow_depth == pytest.approx(2 * RADIUS, rel=0.05)
    depth = _occupied([view_from_above], [[0.0, 0.0, RADIUS - 0.01],  # 1 cm inside the top of the ball
                                          [0.0, 0.0, 0.0],            # its centre
                                          [0.0, 0.0, RADIUS + 0.01],  # 1 cm above it, in the camera's sight
                                          [0.08, 0.0, 0.0],           # beside it: the camera saw past
                                          [0.0, 0.0, RADIUS - 0.13]])  # 13 cm behind the top, past the shadow
    # to the nearer end of the shadow, the seen surface (within the tolerance)
    np.testing.assert_allclose(depth[:2], np.array([0.01, RADIUS]) - SURFACE_TOLERANCE, atol=1.5e-3)
    assert np.all(depth[2:] == 0.0)


def test_a_sphere_counts_its_radius_and_the_depth_is_differentiable_along_the_ray(view_from_above):
    point = torch.tensor([[[0.0, 0.0, RADIUS - 0.005]]], dtype=torch.float64, requires_grad=True)
    space = FreeSpace((view_from_above,), torch.float64)
    inside = space.occupied_depth(point)
    as_sphere = space.occupied_depth(point, torch.tensor([0.01], dtype=torch.float64))
    assert as_sphere.item() == pytest.approx(inside.item() + 0.01, abs=1e-9)
    inside.sum().backward()
    np.testing.assert_allclose(point.grad.numpy().ravel(), [0.0, 0.0, -1.0], atol=0.05)  # deeper into the shadow


def test_a_point_any_view_saw_free_is_free(view_from_above):
    side = np.array([0.5, 0.0, 0.0])
    view_from_side = DepthView.from_cloud(_front_of_ball(side), side)
    point = [0.0, 0.0, -0.045]  # inside the ball's bottom: behind the surface for both cameras
    below_side = [0.045, 0.0, -0.03]  # outside the ball, in the top camera's shadow, in the side camera's sight
    one, both = _occupied([view_from_above], [point, below_side]), _occupied([view_from_above, view_from_side],
                                                                             [point, below_side])
    assert one[0] > 0.0 and both[0] > 0.0
    assert one[1] > 0.0 and both[1] == 0.0


def test_moving_the_frame_moves_the_view(view_from_above):
    p_FK = np.array([0.01, -0.02, 0.03])
    moved = view_from_above.moved(p_FK)
    points = np.array([[0.0, 0.0, 0.0], [0.02, 0.01, 0.04], [0.08, 0.0, 0.0]])
    np.testing.assert_allclose(_occupied([moved], points - p_FK), _occupied([view_from_above], points), atol=1e-12)
    assert _occupied([view_from_above], points)[0] > 0


def test_shadow_depth_is_the_narrower_extent_across_the_view():
    points_C = np.array([[0.0, 0.0, 0.5], [0.1, 0.03, 0.52], [0.05, -0.01, 0.6]])
    assert shadow_depth_of(points_C) == pytest.approx(0.04)


@pytest.mark.parametrize("change, message", [
    ({"depth": np.zeros(5)}, r"depth must be an image \(H, W\)"),
    ({"intrinsics": (0.0, 1.0, 2.0, 2.0)}, r"intrinsics must be \(fx, fy, cx, cy\) with fx, fy > 0"),
    ({"X_FC": np.ones((4, 4))}, "X_FC must be a finite rigid transform"),
    ({"shadow_depth": np.nan}, "shadow_depth must be finite"),
    ({"p_FS": np.zeros(2)}, "p_FS must be 3 finite numbers"),
])
def test_a_bad_view_is_named(change, message):
    good = {"depth": np.ones((4, 4)), "intrinsics": (1.0, 1.0, 2.0, 2.0), "X_FC": np.eye(4), "shadow_depth": 0.05,
            "p_FS": np.zeros(3)}
    with pytest.raises(ValueError, match=f"depth view: {message}"):
        DepthView(**{**good, **change})


def test_a_viewpoint_inside_the_cloud_is_named():
    points = _front_of_ball(np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match=r"viewpoint \[0.0, 0.0, 0.01\]: inside the cloud's extent"):
        DepthView.from_cloud(points, np.array([0.0, 0.0, 0.01]))


def test_free_space_needs_a_view():
    with pytest.raises(ValueError, match="at least one depth view"):
        FreeSpace(())


def test_the_seen_centre_lies_behind_the_centroid_of_what_the_camera_saw(view_from_above):
    """The top half of a ball seen from above has its centroid R/2 above the centre; a quarter
    of the shadow depth (the ball's diameter) behind it is the centre."""
    points = _front_of_ball(np.array([0.0, 0.0, 0.5]))
    assert points.mean(axis=0)[2] == pytest.approx(RADIUS / 2, rel=0.05)
    np.testing.assert_allclose(seen_centre(points, (view_from_above,), 0.25), [0.0, 0.0, 0.0], atol=2e-3)
    np.testing.assert_array_equal(seen_centre(points, (), 0.25), points.mean(axis=0))
    side = np.array([0.5, 0.0, 0.0])
    both = (view_from_above, DepthView.from_cloud(_front_of_ball(side), side))  # each view's own estimate, averaged
    np.testing.assert_allclose(seen_centre(np.concatenate([points, _front_of_ball(side)]), both, 0.25), np.zeros(3),
                               atol=2e-3)
