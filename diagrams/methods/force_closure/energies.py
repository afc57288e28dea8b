"""The energies of the force-closure optimiser (DexGraspNet, Wang et al. 2023), per candidate (B,).

Frames: O the object frame (origin at its centre of mass), C a contact point, L a link, S a
sphere along a hand capsule. Lengths in m, so every term but E_fc is in m or rad.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from diagrams.methods.force_closure.config import ForceClosureConfig
from diagrams.methods.force_closure.contacts import ContactCandidates
from diagrams.methods.force_closure.hand_geometry import HandGeometry
from hand_models import HandKinematics, HandSpec, grasp_to_transform
from object_models.sdf_torch import TorchSdf

TERMS = ("fc", "dis", "pen", "spen", "joint")


def force_closure_energy(p_OC: torch.Tensor, n_OC: torch.Tensor) -> torch.Tensor:
    """E_fc = ||G c||^2 for contacts at p_OC (B, K, 3) with unit object normals n_OC (B, K, 3).

    G = [[I, ..., I], [[p_1]x, ..., [p_K]x]] (6 x 3K) is the grasp matrix and c = (n_1, ..., n_K)
    the stacked normals, so G c = (sum_i n_i, sum_i p_i x n_i): the net wrench of unit normal
    forces at the contacts, zero when they balance (DexGraspNet's relaxed force closure).
    """
    force = n_OC.sum(dim=1)
    torque = torch.linalg.cross(p_OC, n_OC, dim=-1).sum(dim=1)
    return (force ** 2).sum(-1) + (torque ** 2).sum(-1)


def contact_distance_energy(phi_C: torch.Tensor) -> torch.Tensor:
    """E_dis = sum_i |phi(p_i)|: the contacts' distances (B, K) to the object surface."""
    return phi_C.abs().sum(dim=-1)


def penetration_energy(hand_depth: torch.Tensor, object_phi_S: torch.Tensor,
                       sphere_radius: torch.Tensor) -> torch.Tensor:
    """E_pen = sum_j sum_g max(-d_g(q_j), 0) + sum_s max(r_s - phi(p_s), 0).

    The first sum, `hand_depth` (B,) (`HandGeometry.penetration`), is the depth of the object's
    surface points q_j inside the hand's primitives g (d_g their analytic signed distances); the
    second the depth of the hand's capsule spheres (centres p_s, radii r_s (S,)) inside the object
    (phi (B, S), the object's SDF at the centres), which catches fingers that slip between the
    sampled object points.
    """
    return hand_depth + torch.clamp(sphere_radius - object_phi_S, min=0.0).sum(-1)


def self_penetration_energy(geometry: HandGeometry, X_OL: torch.Tensor) -> torch.Tensor:
    """E_spen = sum_(a,b) max(r_a + r_b - ||p_a - p_b||, 0) + sum_(s,k) max(r_s - d_k(p_s), 0).

    Over pairs of capsule spheres on links that are neither the same nor parent and child, and
    pairs of a sphere and a box (d_k its signed distance) on such links; X_OL (B, L, 4, 4).
    """
    p_OS = geometry.sphere_centres(X_OL)  # (B, S, 3)
    r = geometry.sphere_radius.to(X_OL)
    a, b = geometry.sphere_pairs.unbind(-1)
    distance = torch.cdist(p_OS, p_OS, compute_mode="donot_use_mm_for_euclid_dist").flatten(1)
    energy = torch.clamp(r[a] + r[b] - distance[:, geometry.sphere_pair_flat], min=0.0).sum(-1)
    if len(geometry.sphere_box_pairs):
        s, g = geometry.sphere_box_pairs.unbind(-1)
        X_OG = geometry.primitive_poses(X_OL)[:, g]
        distance = geometry.primitive_distance(X_OG, g.expand(len(X_OL), -1), p_OS[:, s])
        energy = energy + torch.clamp(r[s] - distance, min=0.0).sum(-1)
    return energy


def joint_limit_energy(theta: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """E_joint = sum_k max(theta_k - upper_k, 0) + max(lower_k - theta_k, 0), theta (B, 20)."""
    return (torch.clamp(theta - upper, min=0.0) + torch.clamp(lower - theta, min=0.0)).sum(-1)


class GraspEnergy:
    """The weighted sum E(q, contacts) = sum_t w_t E_t for one object.

    `sdf` is the object's SDF, `points_O` (M, 3) its surface points for E_pen; the hand's
    geometry and contact candidates are built with the dtype and device of `points_O`.
    """

    def __init__(self, spec: HandSpec, config: ForceClosureConfig, sdf: TorchSdf, points_O: torch.Tensor):
        dtype, device = points_O.dtype, points_O.device
        self.config = config
        self.sdf = sdf
        self.points_O = points_O
        self.kinematics = HandKinematics(spec, dtype=dtype, device=device)
        self.geometry = HandGeometry(spec, config.spheres_per_capsule, dtype=dtype, device=device)
        self.candidates = ContactCandidates.from_hand(spec, config.palm_contact_grid, config.phalanx_contact_grid,
                                                      dtype=dtype, device=device)
        self.lower = torch.tensor(spec.lower, dtype=dtype, device=device)
        self.upper = torch.tensor(spec.upper, dtype=dtype, device=device)
        self.weights = {t: getattr(config, f"w_{t}") for t in TERMS}

    def __call__(self, q: torch.Tensor, contact_index: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """(E (B,), {term: E_t (B,)}) for grasps q (B, 29) and contact candidates contact_index (B, K)."""
        X_OH, theta = grasp_to_transform(q)
        X_OL = self.kinematics.link_poses(X_OH, theta)
        p_OC = self.candidates.positions(X_OL, contact_index)
        p_OS = self.geometry.sphere_centres(X_OL)
        phi_C, gradient = self.sdf.query_and_gradient(p_OC)
        n_OC = F.normalize(gradient, dim=-1)
        points = self.points_O.expand(len(q), -1, -1)
        terms = {
            "fc": force_closure_energy(p_OC, n_OC),
            "dis": contact_distance_energy(phi_C),
            "pen": penetration_energy(self.geometry.penetration(X_OL, points), self.sdf.query(p_OS),
                                      self.geometry.sphere_radius.to(phi_C)),
            "spen": self_penetration_energy(self.geometry, X_OL),
            "joint": joint_limit_energy(theta, self.lower, self.upper),
        }
        return sum(self.weights[t] * terms[t] for t in TERMS), terms
