"""Batched forward kinematics of the hand in torch, matching Drake's MultibodyPlant.

Frames: O is any reference frame (object or world), H the palm link frame, L a link
frame (see `hand_models.spec`). For each joint, X_PC(θ) = X_PJ · Rot(axis_J, θ).
"""

from __future__ import annotations

import numpy as np
import torch

from hand_models.spec import HandSpec


class HandKinematics:
    """Forward kinematics for `spec`: link poses X_OL for a batch of palm poses and angles.

    Constants are built with `dtype` on `device`; inputs on another device or dtype get
    the constants moved to match them.
    """

    def __init__(self, spec: HandSpec, dtype: torch.dtype = torch.float64, device=None):
        self.spec = spec
        self.link_index = {name: i for i, name in enumerate(spec.link_names)}
        palm = self.link_index[spec.palm_link]
        joint_index = {name: i for i, name in enumerate(spec.joint_names)}

        # Topological order: a joint comes after the joint that moves its parent link.
        done, order, pending = {palm}, [], list(spec.joints)
        while pending:
            ready = [j for j in pending if self.link_index[j.parent] in done]
            if not ready:
                raise ValueError(f"hand '{spec.name}': links not connected to the palm: "
                                 f"{sorted(j.child for j in pending)}")
            for j in ready:
                order.append((joint_index[j.name], self.link_index[j.parent], self.link_index[j.child]))
                done.add(self.link_index[j.child])
                pending.remove(j)
        self._order = order
        self._palm = palm

        X_PJ = torch.tensor(np.stack([j.X_PJ for j in spec.joints]), dtype=dtype, device=device)
        axis_J = torch.tensor(np.stack([j.axis_J for j in spec.joints]), dtype=dtype, device=device)
        zero = torch.zeros_like(axis_J[:, 0])
        ax, ay, az = axis_J.unbind(-1)
        K = torch.stack(  # skew(axis_J): K v = axis_J × v
            [torch.stack([zero, -az, ay], -1), torch.stack([az, zero, -ax], -1), torch.stack([-ay, ax, zero], -1)],
            dim=-2,
        )
        self._R_PJ, self._p_PJ, self._K, self._KK = X_PJ[:, :3, :3], X_PJ[:, :3, 3], K, K @ K

    def link_poses(self, X_OH: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
        """X_OL for every link in `spec.link_names` order.

        X_OH: (..., 4, 4) palm poses in O; theta: (..., 20) joint angles in
        `spec.joint_names` order. Returns (..., L, 4, 4); the palm's entry is X_OH.
        """
        n = self.spec.num_joints
        if X_OH.shape[-2:] != (4, 4):
            raise ValueError(f"X_OH: expected shape (..., 4, 4), got {tuple(X_OH.shape)}")
        if theta.shape[-1:] != (n,) or theta.shape[:-1] != X_OH.shape[:-2]:
            raise ValueError(
                f"theta: expected shape {tuple(X_OH.shape[:-2]) + (n,)} to match X_OH, got {tuple(theta.shape)}"
            )
        R_PJ, p_PJ, K, KK = (t.to(theta) for t in (self._R_PJ, self._p_PJ, self._K, self._KK))
        batch = theta.shape[:-1]
        s = torch.sin(theta)[..., None, None]
        c = torch.cos(theta)[..., None, None]
        R_JC = torch.eye(3, dtype=theta.dtype, device=theta.device) + s * K + (1 - c) * KK  # (..., n, 3, 3)

        # X_PC = X_PJ · [R_JC 0; 0 1]  (the joint does not translate)
        R_PC = R_PJ @ R_JC
        p_PC = p_PJ.expand(*batch, n, 3)

        poses = [None] * len(self.spec.link_names)
        poses[self._palm] = X_OH
        for j, parent, child in self._order:
            X_OP = poses[parent]
            R_OC = X_OP[..., :3, :3] @ R_PC[..., j, :, :]
            p_OC = X_OP[..., :3, :3] @ p_PC[..., j, :, None] + X_OP[..., :3, 3:]
            bottom = X_OP[..., 3:, :]
            poses[child] = torch.cat([torch.cat([R_OC, p_OC], dim=-1), bottom], dim=-2)
        return torch.stack(poses, dim=-3)
