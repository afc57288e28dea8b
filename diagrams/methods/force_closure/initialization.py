"""Initial grasps for the optimiser: open-ish hands whose palms face the object's surface."""

from __future__ import annotations

import torch

from diagrams.methods.force_closure.config import ForceClosureConfig
from hand_models import HandSpec, frames_facing, matrix_to_rotation_6d


def _rodrigues(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rotations (B, 3, 3) by angle (B,) about unit axes (B, 3)."""
    x, y, z = axis.unbind(-1)
    zero = torch.zeros_like(x)
    K = torch.stack([torch.stack([zero, -z, y], -1), torch.stack([z, zero, -x], -1),
                     torch.stack([-y, x, zero], -1)], dim=-2)
    s, c = torch.sin(angle)[:, None, None], torch.cos(angle)[:, None, None]
    return torch.eye(3, dtype=axis.dtype, device=axis.device) + s * K + (1 - c) * (K @ K)


def initial_grasps(spec: HandSpec, config: ForceClosureConfig, points_O: torch.Tensor, normals_O: torch.Tensor,
                   num: int, generator: torch.Generator) -> torch.Tensor:
    """q (num, 29) on the dtype and device of points_O (N, 3), drawn with `generator` (on its own
    device, so a seed gives the same grasps on any device).

    Each palm faces a random surface point p with outward normal n: z_H = -n tilted by a random
    angle (std `init_tilt`) about a random axis across n, a random roll about n, and the palm point
    (a, 0, h + d) at p (a = `init_toward_fingers`, h the palm's half thickness, d drawn from
    `init_distance`). Flexion joints are uniform in `init_flexion`, the others the open pose
    plus noise of std `init_joint_jitter`; all are clamped into the joint limits.
    """
    dtype, device = points_O.dtype, points_O.device

    def uniform(*shape):
        return torch.rand(*shape, generator=generator, device=generator.device).to(dtype=dtype, device=device)

    def normal(*shape):
        return torch.randn(*shape, generator=generator, device=generator.device).to(dtype=dtype, device=device)

    index = torch.randint(len(points_O), (num,), generator=generator, device=generator.device).to(device)
    p, n = points_O[index], torch.nn.functional.normalize(normals_O[index], dim=-1)
    R_OH = frames_facing(n, (2 * uniform(num) - 1) * torch.pi)
    across = torch.nn.functional.normalize(torch.linalg.cross(n, normal(num, 3), dim=-1), dim=-1)
    R_OH = _rodrigues(across, config.init_tilt * normal(num)) @ R_OH
    (kind, _, size), = spec.collision_primitives()[spec.palm_link]
    half_thickness = size[2] / 2 if kind == "box" else size[0]
    lo, hi = config.init_distance
    d = lo + (hi - lo) * uniform(num)
    p_OH = p - (half_thickness + d)[:, None] * R_OH[:, :, 2] - config.init_toward_fingers * R_OH[:, :, 0]

    lower, upper, open_pose, flexion = (torch.tensor(a, dtype=dtype, device=device) for a in
                                        (spec.lower, spec.upper, spec.open_pose, spec.is_flexion))
    f_lo, f_hi = config.init_flexion
    theta = torch.where(flexion.bool(), f_lo + (f_hi - f_lo) * uniform(num, spec.num_joints),
                        open_pose + config.init_joint_jitter * normal(num, spec.num_joints))
    theta = torch.maximum(torch.minimum(theta, upper), lower)
    return torch.cat([p_OH, matrix_to_rotation_6d(R_OH), theta], dim=-1)
