"""The tactile force field shared by all 16 sensors, and its batched evaluation.

Model: each taxel T carries a skin layer of thickness delta over the link's collision
surface. With phi the object's signed distance at the taxel (negative inside the object), the
skin is compressed by delta - phi and reads the normal pressure

    p = k * max(0, delta - phi)

(a linear, uncoupled "bed of springs" skin: effective modulus k * delta). A taxel farther than
delta from the object reads exactly 0. The contact normal is the object's outward surface
normal at the taxel, n_O = grad(phi) / |grad(phi)|, expressed in the object frame O; the force
the object exerts on the taxel points along +n_O. Units: phi, delta in m; p in N/cm^2
(1 N/cm^2 = 10 kPa); k in N/cm^2 per m of compression. Defaults: delta = 2 mm and
k = 1000 N/cm^2 per m (1 N/cm^2 per mm, effective modulus 20 kPa, a soft silicone skin), so a
taxel touching the surface (phi = 0) reads 2 N/cm^2 and typical grasp readings are O(1).

Nothing here uses Drake (only torch, numpy and the layout), so a batch of environments
(training, the benchmarks) calls `tactile_from_poses` directly, on the device its poses live
on. `taxel_positions`, `skin_pressure` and `pressure_from_poses` also take numpy arrays and an
`SdfGrid`, the cheapest path for the one environment of a simulated station on the CPU.
"""

import dataclasses

import numpy as np
import torch

from hand_models.tactile_layout import TactileLayout
from object_models.sdf_torch import TorchSdf


@dataclasses.dataclass
class TactileConfig:
    """The skin model (see the module docstring), loadable with ``yaml_load_typed``.

    ``device`` is where the tactile LeafSystem evaluates its one environment ("cpu" or a
    torch device such as "cuda"); batched callers choose their own device.
    """

    skin_thickness: float = 0.002  # delta, m
    stiffness: float = 1000.0  # k, N/cm^2 per m of skin compression
    device: str = "cpu"

    def check(self) -> None:
        """Raises ValueError naming the first field out of its range."""
        if not self.skin_thickness >= 0.0:
            raise ValueError(f"TactileConfig.skin_thickness: must be >= 0 m, got {self.skin_thickness}")
        if not self.stiffness > 0.0:
            raise ValueError(f"TactileConfig.stiffness: must be > 0, got {self.stiffness}")


def skin_pressure(phi, config: TactileConfig):
    """p = k * max(0, delta - phi), in N/cm^2, elementwise (a torch tensor or a numpy array)."""
    return config.stiffness * (config.skin_thickness - phi).clip(min=0.0)


def taxel_positions(layout: TactileLayout, X_OL):
    """p_OT (B, T, 3): every taxel of `layout` in the object frame O, from X_OL (B, S, 4, 4),
    the pose in O of each tactile link, S = len(layout.links) in `layout.links` order (a torch
    tensor, or a numpy array for a numpy result)."""
    S = len(layout.links)
    if X_OL.ndim != 4 or tuple(X_OL.shape[1:]) != (S, 4, 4):
        raise ValueError(f"X_OL: expected shape (B, {S}, 4, 4), got {tuple(X_OL.shape)}")
    if isinstance(X_OL, np.ndarray):
        X_OT = X_OL[:, layout.link_row]
        return np.einsum("btij,tj->bti", X_OT[..., :3, :3], layout.p_LT) + X_OT[..., :3, 3]
    link_row = torch.as_tensor(layout.link_row, device=X_OL.device)
    p_LT = torch.as_tensor(layout.p_LT, dtype=X_OL.dtype, device=X_OL.device)
    X_OT = X_OL.index_select(1, link_row)  # (B, T, 4, 4): each taxel's link pose (not X_OL[:, link_row]: slow)
    return (X_OT[..., :3, :3] @ p_LT[..., None])[..., 0] + X_OT[..., :3, 3]


def tactile_from_poses(layout: TactileLayout, sdf: TorchSdf, X_OL: torch.Tensor,
                       config: TactileConfig | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Pressures (B, T) and contact normals n_O (B, T, 3) of every taxel of `layout`.

    X_OL: (B, S, 4, 4) pose in the object frame O of each tactile link (`taxel_positions`; B
    environments; `sdf` holds one grid for all or one per environment). All B * T taxels go
    through one batched SDF query, on X_OL's device and dtype. `config` defaults to
    `TactileConfig()`.
    """
    config = config if config is not None else TactileConfig()
    phi, gradient = sdf.query_and_gradient(taxel_positions(layout, X_OL))
    return skin_pressure(phi, config), torch.nn.functional.normalize(gradient, dim=-1)


def pressure_from_poses(layout: TactileLayout, sdf, X_OL, config: TactileConfig | None = None):
    """The pressures (B, T) of `tactile_from_poses` alone (the same values), from one SDF
    sample per taxel instead of the seven the normals need: a `TorchSdf` and a tensor X_OL,
    or an `SdfGrid` and a numpy X_OL (the same values to rounding)."""
    config = config if config is not None else TactileConfig()
    return skin_pressure(sdf.query(taxel_positions(layout, X_OL)), config)
