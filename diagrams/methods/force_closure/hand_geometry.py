"""The hand's collision geometry in torch: analytic signed distances to its boxes and capsules,
and spheres along its capsules for self-penetration.

Frames: O the object frame, L a link frame, G a primitive's frame (`HandSpec.collision_primitives`);
a box is centred at G with half extents h, a capsule is the set of points within radius r of the
segment from (0, 0, -l/2) to (0, 0, l/2) in G.
"""

from __future__ import annotations

import numpy as np
import torch

from hand_models import HandSpec


def box_signed_distance(p_GQ: torch.Tensor, half_extents: torch.Tensor) -> torch.Tensor:
    """Signed distance (...,) of points p_GQ (..., 3) to boxes of half extents (..., 3) centred
    at G: with u = |p| - h, ||max(u, 0)|| + min(max_k u_k, 0) (negative inside)."""
    u = p_GQ.abs() - half_extents
    outside = torch.linalg.vector_norm(torch.clamp(u, min=0.0), dim=-1)
    return outside + torch.clamp(u.amax(dim=-1), max=0.0)


def capsule_signed_distance(p_GQ: torch.Tensor, radius: torch.Tensor, half_length: torch.Tensor) -> torch.Tensor:
    """Signed distance (...,) of points p_GQ (..., 3) to capsules along G's z: the distance to
    the segment z in [-half_length, half_length] minus the radius (negative inside)."""
    z = torch.maximum(torch.minimum(p_GQ[..., 2], half_length), -half_length)
    axis_point = torch.stack([torch.zeros_like(z), torch.zeros_like(z), z], dim=-1)
    return torch.linalg.vector_norm(p_GQ - axis_point, dim=-1) - radius


class HandGeometry:
    """The collision primitives of `spec` as tensors (`dtype` on `device`), P of them, each with
    the index `link` (P,) of its link in `spec.link_names`, its pose X_LG (P, 4, 4), `is_box` (P,),
    box half extents (P, 3) and capsule radius and half length (P,) (zero where they do not apply).

    Every capsule also carries `spheres_per_capsule` spheres of its radius with centres evenly
    along its segment (ends included when there are two or more), for self-penetration, and
    every box 27 probe points (`box_probe_points`).
    """

    def __init__(self, spec: HandSpec, spheres_per_capsule: int = 3, dtype: torch.dtype = torch.float32,
                 device=None):
        if spheres_per_capsule < 1:
            raise ValueError(f"hand geometry: spheres_per_capsule must be at least 1, got {spheres_per_capsule}")
        link_index = {name: i for i, name in enumerate(spec.link_names)}
        primitives = [(link_index[link], kind, X_LG, size)
                      for link, shapes in spec.collision_primitives().items() for kind, X_LG, size in shapes]
        if not any(kind == "capsule" for _, kind, _, _ in primitives):
            raise ValueError(f"hand '{spec.name}': has no capsule collision primitives")

        def tensor(a):
            return torch.as_tensor(np.asarray(a, dtype=float), dtype=dtype, device=device)

        self.link = torch.tensor([p[0] for p in primitives], dtype=torch.long, device=device)
        self.is_box = torch.tensor([p[1] == "box" for p in primitives], device=device)
        self.X_LG = tensor(np.stack([p[2] for p in primitives]))
        self.half_extents = tensor([np.asarray(p[3]) / 2 if p[1] == "box" else np.zeros(3) for p in primitives])
        self.radius = tensor([p[3][0] if p[1] == "capsule" else 0.0 for p in primitives])
        self.half_length = tensor([p[3][1] / 2 if p[1] == "capsule" else 0.0 for p in primitives])
        self.bounding_radius = torch.linalg.vector_norm(self.half_extents, dim=-1) + self.radius + self.half_length

        # Spheres S along each capsule, as positions p_LS in the capsule's link frame.
        capsules = [p for p in primitives if p[1] == "capsule"]
        t = np.linspace(-1.0, 1.0, spheres_per_capsule) if spheres_per_capsule > 1 else np.zeros(1)
        p_GS = np.zeros((len(capsules), spheres_per_capsule, 3))
        p_GS[..., 2] = t[None, :] * np.array([c[3][1] / 2 for c in capsules])[:, None]
        X_LC = np.stack([c[2] for c in capsules])
        p_LS = np.einsum("cij,csj->csi", X_LC[:, :3, :3], p_GS) + X_LC[:, None, :3, 3]
        self.p_LS = tensor(p_LS.reshape(-1, 3))
        self.sphere_link = torch.tensor([c[0] for c in capsules for _ in range(spheres_per_capsule)],
                                        dtype=torch.long, device=device)
        self.sphere_radius = tensor([c[3][0] for c in capsules for _ in range(spheres_per_capsule)])

        # Probe points on each box: a 3 x 3 x 3 grid over it (corners, edges, faces, centre), in G.
        grid = np.stack(np.meshgrid(*[np.array([-1.0, 0.0, 1.0])] * 3, indexing="ij"), -1).reshape(-1, 3)
        box_indices = [g for g, p in enumerate(primitives) if p[1] == "box"]
        self.box_probe_primitive = torch.tensor(np.repeat(box_indices, len(grid)), dtype=torch.long, device=device)
        self.p_GB = tensor(np.concatenate([grid * np.asarray(primitives[g][3]) / 2 for g in box_indices])
                           if box_indices else np.zeros((0, 3)))

        # Self-penetration pairs: spheres on different links that are not parent and child
        # (skipping links without geometry), and spheres against boxes on such links.
        geometric = {p[0] for p in primitives}
        adjacent = set()
        for link in spec.link_names:
            parent = spec.parent_of(link)
            while parent is not None and link_index[parent] not in geometric:
                parent = spec.parent_of(parent)
            if parent is not None:
                adjacent |= {(link_index[link], link_index[parent]), (link_index[parent], link_index[link])}
        links = self.sphere_link.tolist()
        boxes = [(g, p[0]) for g, p in enumerate(primitives) if p[1] == "box"]
        pairs = [(a, b) for a in range(len(links)) for b in range(a + 1, len(links))
                 if links[a] != links[b] and (links[a], links[b]) not in adjacent]
        self.sphere_pairs = torch.tensor(pairs, dtype=torch.long, device=device).reshape(-1, 2)
        self.sphere_pair_flat = self.sphere_pairs[:, 0] * len(links) + self.sphere_pairs[:, 1]  # into (S, S)
        box_pairs = [(s, g) for s in range(len(links)) for g, box_link in boxes
                     if links[s] != box_link and (links[s], box_link) not in adjacent]
        self.sphere_box_pairs = torch.tensor(box_pairs, dtype=torch.long, device=device).reshape(-1, 2)

    def primitive_poses(self, X_OL: torch.Tensor) -> torch.Tensor:
        """X_OG (B, P, 4, 4) of every primitive for link poses X_OL (B, L, 4, 4)."""
        return X_OL[:, self.link] @ self.X_LG.to(X_OL)

    def sphere_centres(self, X_OL: torch.Tensor) -> torch.Tensor:
        """Centres p_OS (B, S, 3) of the capsule spheres for link poses X_OL (B, L, 4, 4)."""
        X_OS = X_OL[:, self.sphere_link]
        return (X_OS[..., :3, :3] @ self.p_LS.to(X_OL)[..., None])[..., 0] + X_OS[..., :3, 3]

    def box_probe_points(self, X_OL: torch.Tensor) -> torch.Tensor:
        """Probe points p_OB (B, 27 per box, 3) on the boxes (a 3 x 3 x 3 grid over each) for link
        poses X_OL (B, L, 4, 4): where no object point is, they tell where a box lies."""
        X_OG = self.primitive_poses(X_OL)[:, self.box_probe_primitive]
        return (X_OG[..., :3, :3] @ self.p_GB.to(X_OL)[..., None])[..., 0] + X_OG[..., :3, 3]

    def primitive_distance(self, X_OG: torch.Tensor, primitive: torch.Tensor, p_OQ: torch.Tensor) -> torch.Tensor:
        """Signed distance (...,) of points p_OQ (..., 3) to primitives number `primitive` (...,)
        posed at X_OG (..., 4, 4)."""
        p_GQ = torch.einsum("...ji,...j->...i", X_OG[..., :3, :3], p_OQ - X_OG[..., :3, 3])  # R_OG^T (p - p_OG)
        box = box_signed_distance(p_GQ, self.half_extents.to(p_OQ)[primitive])
        capsule = capsule_signed_distance(p_GQ, self.radius.to(p_OQ)[primitive],
                                          self.half_length.to(p_OQ)[primitive])
        return torch.where(self.is_box.to(primitive.device)[primitive], box, capsule)

    def penetration(self, X_OL: torch.Tensor, p_OQ: torch.Tensor, deepest: bool = False) -> torch.Tensor:
        """sum_j sum_g max(-d_g(q_j), 0) (B,): the depths of points p_OQ (B, N, 3) inside each
        primitive g of the hand at X_OL (B, L, 4, 4); with ``deepest``, their maximum instead of
        their sum. Only pairs within a primitive's bounding sphere are evaluated (the others
        contribute exactly zero)."""
        X_OG = self.primitive_poses(X_OL)
        with torch.no_grad():
            near = torch.cdist(p_OQ, X_OG[..., :3, 3]) < self.bounding_radius.to(p_OQ)  # (B, N, P)
            b, j, g = near.nonzero(as_tuple=True)
        depth = torch.clamp(-self.primitive_distance(X_OG[b, g], g, p_OQ[b, j]), min=0.0)
        zeros = torch.zeros(len(p_OQ), dtype=p_OQ.dtype, device=p_OQ.device)
        return zeros.scatter_reduce(0, b, depth, "amax") if deepest else zeros.index_add(0, b, depth)
