"""The analytic heuristic grasp method: palm on a surface normal, facing the surface.

For a sampled surface point p_i with outward normal n_i, the palm frame H gets its palmar
normal z_H = -n_i, a random roll about n_i, and the hand's open pre-shape; it is placed so
that the palm point p_HA = (a, 0, h) (on the palmar face, a towards the finger bases, where
a power grasp presses the object) lies at p_i + c n_i: p_OH = p_i + (h + c) n_i - a x_H
(h: half the palm's thickness, c: clearance). Candidates are
ranked by score = -d_COM - w_wrap |x_H . a| - w_clear max(0, -phi_min): d_COM is the
distance from the object's centre of mass to the approach line through p_i along n_i, a the
object's principal axis of largest extent (so fingers that wrap around it score higher),
phi_min the smallest clearance of the hand's collision primitives to the object (from its
SDF grid) at q.
"""

from __future__ import annotations

import numpy as np
import torch

from diagrams.methods import GraspMethod, GraspRequest, RankedGrasps, register_method
from hand_models import HandKinematics, HandSpec, transform_to_grasp

CLEARANCE = 0.01
ANCHOR_TOWARD_FINGERS = 0.03
CLEARANCE_WEIGHT = 10.0
WRAP_WEIGHT = 0.02


def _frames_facing(normals_O: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Rotations R_OH (B, 3, 3) whose z axis is -n and whose x axis is rolled by ``roll`` about it."""
    z = -normals_O / np.linalg.norm(normals_O, axis=1, keepdims=True)
    helper = np.where(np.abs(z[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    x0 = np.cross(helper, z)
    x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
    y0 = np.cross(z, x0)
    c, s = np.cos(roll)[:, None], np.sin(roll)[:, None]
    x = c * x0 + s * y0
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


def _longest_axis(points_O: np.ndarray) -> np.ndarray:
    """Unit principal axis of largest variance of a point cloud."""
    centred = points_O - points_O.mean(axis=0)
    return np.linalg.eigh(centred.T @ centred)[1][:, -1]


class _HandSamplePoints:
    """Points on the axes of the hand's collision primitives with their radii, per link."""

    def __init__(self, hand: HandSpec):
        link_rows, points_L, radii = [], [], []
        for row, link in enumerate(hand.link_names):
            for kind, X_LG, size in hand.collision_primitives().get(link, []):
                if kind == "box":
                    half = np.asarray(size) / 2
                    grid = np.stack(np.meshgrid(*[np.linspace(-h, h, 3) for h in half], indexing="ij"), -1)
                    local, radius = grid.reshape(-1, 3), 0.0
                else:
                    radius, length = size
                    local = np.array([[0.0, 0.0, t] for t in np.linspace(-length / 2, length / 2, 3)])
                p_L = local @ X_LG[:3, :3].T + X_LG[:3, 3]
                link_rows += [row] * len(p_L)
                points_L.append(p_L)
                radii += [radius] * len(p_L)
        self.link_rows = torch.tensor(link_rows)
        self.p_L = torch.tensor(np.concatenate(points_L), dtype=torch.float64)
        self.radii = np.asarray(radii)

    def in_object_frame(self, X_OL: torch.Tensor) -> np.ndarray:
        """(B, P, 3) sample points in O, from link poses X_OL (B, L, 4, 4)."""
        X = X_OL[:, self.link_rows]
        return (torch.einsum("bpij,pj->bpi", X[..., :3, :3], self.p_L) + X[..., :3, 3]).numpy()


@register_method("heuristic")
class NormalStandoffHeuristic(GraspMethod):
    """Palm along a surface normal at a standoff, facing the surface, random roll, open pre-shape."""

    def __init__(self):
        self._hand_cache: tuple[HandSpec, HandKinematics, _HandSamplePoints, float] | None = None

    def _hand_tools(self, hand: HandSpec):
        if self._hand_cache is None or self._hand_cache[0] is not hand:
            (kind, _, size), = hand.collision_primitives()[hand.palm_link]
            half_thickness = size[2] / 2 if kind == "box" else size[0]
            self._hand_cache = (hand, HandKinematics(hand), _HandSamplePoints(hand), half_thickness)
        return self._hand_cache[1:]

    def propose(self, request: GraspRequest) -> RankedGrasps:
        kinematics, samples, half_thickness = self._hand_tools(request.hand)
        rng, n = request.rng, request.num_candidates
        index = rng.integers(0, len(request.points_O), size=n)
        p_i, n_i = request.points_O[index], request.normals_O[index]
        n_i = n_i / np.linalg.norm(n_i, axis=1, keepdims=True)
        X_OH = np.tile(np.eye(4), (n, 1, 1))
        X_OH[:, :3, :3] = _frames_facing(n_i, rng.uniform(-np.pi, np.pi, size=n))
        X_OH[:, :3, 3] = p_i + (half_thickness + CLEARANCE) * n_i - ANCHOR_TOWARD_FINGERS * X_OH[:, :3, 0]
        theta = np.tile(request.hand.open_pose, (n, 1))
        X_OH_t, theta_t = torch.from_numpy(X_OH), torch.from_numpy(theta)
        points_O = samples.in_object_frame(kinematics.link_poses(X_OH_t, theta_t))
        phi = request.asset.sdf.query(points_O.reshape(-1, 3)).reshape(n, -1) - samples.radii
        d_com = np.linalg.norm(np.cross(-p_i, n_i), axis=1)
        wrap = np.abs(X_OH[:, :3, 0] @ _longest_axis(request.points_O))
        scores = -d_com - WRAP_WEIGHT * wrap - CLEARANCE_WEIGHT * np.maximum(0.0, -phi.min(axis=1))
        order = np.argsort(-scores, kind="stable")[: request.num_grasps]
        q = transform_to_grasp(X_OH_t[order], theta_t[order]).numpy()
        return RankedGrasps(q, scores[order])
