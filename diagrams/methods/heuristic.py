"""The analytic heuristic grasp method: palm on a surface normal, facing the surface.

For a sampled surface point p_i with outward normal n_i, the palm frame H gets its palmar
normal z_H = -n_i, a random roll about n_i, and the hand's open pre-shape; it is placed so
that the palm anchor point A (`hand_models.palm_anchor`: p_HA = (a, 0, h) on the palmar face,
a towards the finger bases, where a power grasp presses the object) lies at p_i + c n_i:
p_OH = p_i + c n_i - R_OH p_HA = p_i + (h + c) n_i - a x_H (c: clearance). Candidates are ranked by

    score = -d_COM - w_wrap |x_H . a_long| - w_pen depth

d_COM: the distance from the object's centre of mass to the approach line through p_i
along n_i; a_long: the object's principal axis of largest extent (fingers that wrap around
it score higher); depth: the deepest hand-object penetration at q from the request's verifier (the
pre-check, protocol phase 1, which a method may run).
"""

from __future__ import annotations

import numpy as np
import torch

from diagrams.methods.interface import GraspMethod, GraspRequest, RankedGrasps
from hand_models import frames_facing, transform_to_grasp
from hand_models.palm_anchor import palm_anchor_H

CLEARANCE = 0.01
WRAP_WEIGHT = 0.02
PENETRATION_WEIGHT = 10.0


def _longest_axis(points_O: np.ndarray) -> np.ndarray:
    """Unit principal axis of largest variance of a point cloud."""
    centred = points_O - points_O.mean(axis=0)
    return np.linalg.eigh(centred.T @ centred)[1][:, -1]


class NormalStandoffHeuristic(GraspMethod):
    """Palm along a surface normal at a standoff, facing the surface, random roll, open pre-shape."""

    description = "analytic baseline: the open palm on a surface normal, ranked by COM distance and wrap"

    def propose(self, request: GraspRequest) -> RankedGrasps:
        return self.propose_at(request, np.arange(len(request.points_O)))

    def propose_at(self, request: GraspRequest, anchors: np.ndarray) -> RankedGrasps:
        """Like ``propose``, with the surface points p_i drawn from the point indices ``anchors``."""
        anchors = np.asarray(anchors)
        if anchors.ndim != 1 or len(anchors) == 0 or anchors.min() < 0 or anchors.max() >= len(request.points_O):
            raise ValueError(f"heuristic: anchors must be a non-empty list of point indices below "
                             f"{len(request.points_O)}")
        hand, rng, n = request.hand, request.rng, request.num_candidates
        p_HA = palm_anchor_H(hand)
        index = anchors[rng.integers(0, len(anchors), size=n)]
        p_i, n_i = request.points_O[index], request.normals_O[index]
        n_i = n_i / np.linalg.norm(n_i, axis=1, keepdims=True)
        X_OH = np.tile(np.eye(4), (n, 1, 1))
        roll = rng.uniform(-np.pi, np.pi, size=n)
        X_OH[:, :3, :3] = frames_facing(torch.from_numpy(n_i), torch.from_numpy(roll)).numpy()
        X_OH[:, :3, 3] = p_i + CLEARANCE * n_i - X_OH[:, :3, :3] @ p_HA
        q = transform_to_grasp(torch.from_numpy(X_OH), torch.from_numpy(np.tile(hand.open_pose, (n, 1)))).numpy()
        depth = request.verifier.penetration(q)
        d_com = np.linalg.norm(np.cross(-p_i, n_i), axis=1)
        wrap = np.abs(X_OH[:, :3, 0] @ _longest_axis(request.points_O))
        scores = -d_com - WRAP_WEIGHT * wrap - PENETRATION_WEIGHT * depth
        order = np.argsort(-scores, kind="stable")[: request.num_grasps]
        return RankedGrasps(q[order], scores[order])
