import numpy as np
import pytest

from learned.where2grasp.target import AnchorTargetConfig, HandGeometry, analytic_target

HALF = np.array([0.03, 0.03, 0.1])  # a bar, long along z
HAND = HandGeometry(palm_radius=0.0425, aperture=0.102)


class BoxSdf:
    def __init__(self, half):
        self.half = half

    def query(self, p):
        q = np.abs(p) - self.half
        return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)


def box_surface(half, n, rng):
    areas = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]]).repeat(2)
    face = rng.choice(6, size=n, p=areas / areas.sum())
    axis, sign = face // 2, np.where(face % 2 == 0, 1.0, -1.0)
    p = rng.uniform(-1, 1, size=(n, 3)) * half
    p[np.arange(n), axis] = sign * half[axis]
    normals = np.zeros((n, 3))
    normals[np.arange(n), axis] = sign
    return p, normals


def test_hand_geometry_from_the_hand():
    h = HandGeometry.from_hand()
    assert h.palm_radius == pytest.approx(0.0425)
    assert 0.08 < h.aperture < 0.12


def test_bar_side_beats_end_cap_and_far_side():
    p, n = box_surface(HALF, 1024, np.random.default_rng(0))
    s, m = analytic_target(p, n, BoxSdf(HALF), HAND)
    assert s.shape == m.shape == (1024,) and m.all() and (s >= 0).all() and (s <= 1).all()
    side = (n[:, 0] != 0) & (np.abs(p[:, 2]) < 0.02) & (np.abs(p[:, 1]) < 0.015)
    cap = n[:, 2] != 0
    side_end = (n[:, 0] != 0) & (np.abs(p[:, 2]) > 0.085) & (np.abs(p[:, 1]) < 0.015)
    assert s[side].mean() > 0.5 > 0.05 > s[cap].mean()
    assert s[side].mean() > s[side_end].mean() + 0.2
    order = np.random.default_rng(5).permutation(len(p))  # each point's score, not its place in the cloud
    s_perm, m_perm = analytic_target(p[order], n[order], BoxSdf(HALF), HAND)
    assert np.allclose(s_perm, s[order], atol=1e-9) and np.array_equal(m_perm, m[order])


def test_blocked_approach_and_scale():
    p, n = box_surface(HALF, 1024, np.random.default_rng(1))
    probe = np.argmin(np.linalg.norm(p - [0.03, 0.0, 0.0], axis=1))
    clear, _ = analytic_target(p, n, BoxSdf(HALF), HAND)
    above = p[probe] + np.array([0.03, 0.0, 0.0]) + np.random.default_rng(2).normal(scale=0.003, size=(20, 3))
    p2 = np.concatenate([p, above])
    n2 = np.concatenate([n, np.tile([1.0, 0, 0], (20, 1))])
    blocked, _ = analytic_target(p2, n2, BoxSdf(HALF), HAND)
    assert blocked[probe] < 0.1 * clear[probe]
    # Scaled up 2x, the bar's side (now 12 cm thick) is beyond the aperture.
    big, _ = analytic_target(p, n, BoxSdf(HALF), HAND, scale=2.0)
    assert big[probe] < 0.2 * clear[probe]


def test_mask_excludes_undefined_points():
    p, n = box_surface(HALF, 512, np.random.default_rng(3))
    n[0] = 0.0
    n[1] = np.nan
    p[2] = [0.2, 0.2, 0.2]  # off the object: the ray never enters
    s, m = analytic_target(p, n, BoxSdf(HALF), HAND, AnchorTargetConfig())
    assert not m[:3].any() and (s[:3] == 0).all() and m[3:].mean() > 0.95
    with pytest.raises(ValueError, match="must both be"):
        analytic_target(p, n[:, :2], BoxSdf(HALF), HAND)
