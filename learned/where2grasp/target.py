"""The analytic palm-anchor target s_i* and its mask M (paper II-B), from local geometry.

For a surface point p_i with outward unit normal n_i (object frame O, origin at the COM), with
d_ij = p_j - p_i, axial a_ij = d_ij . n_i and lateral l_ij = |d_ij - a_ij n_i|:

    s_i* = g_clear,i * g_span,i * g_com,i * (1 + f_i) / 2,  in [0, 1]

- flatness f_i = 1 - 3 lambda_0 / (lambda_0 + lambda_1 + lambda_2), lambda ascending eigenvalues
  of the covariance of the neighbours {p_j : |d_ij| < r_palm} (a palm-sized patch; 1 = flat);
- approach clearance g_clear,i = exp(-h_i / h_0), h_i = max(0, max{a_ij : l_ij < r_palm,
  a_ij > delta}): the palm, coming in along -n_i, meets no point of the cloud inside the
  cylinder of radius r_palm along +n_i (concave patches and overhangs score low);
- aperture span g_span,i = sigmoid((A - t_i) / (tau A)), t_i the object's extent along -n_i
  (the last depth s <= 1.5 A where the SDF at p_i - s n_i is negative): the fingers, of reach
  A, can wrap the object across the patch normal;
- centre of mass g_com,i = exp(-|p_i x n_i|^2 / (2 rho^2)), |p_i x n_i| the distance of the
  COM from the approach line through p_i along n_i (rho = 1.5 r_palm).

r_palm = half the smaller side of the palm box and A = the longest non-thumb finger
(pip + dip offsets + distal reach), both from `HandSpec`. M_i: n_i finite and nonzero, the ray
enters the object (SDF < 0 within `entry_depth` below p_i) and the patch has at least
`min_neighbours` points. Cost: O(N^2) pairwise terms plus N * 1.5 A / step SDF queries
(about 0.2 s for N = 1024).
"""

from dataclasses import dataclass

import numpy as np

from hand_models import HandSpec


@dataclass(frozen=True)
class HandGeometry:
    """The two hand sizes the target uses, in metres."""

    palm_radius: float
    aperture: float

    @classmethod
    def from_hand(cls, hand: HandSpec | None = None) -> "HandGeometry":
        hand = hand if hand is not None else HandSpec.load()
        primitives = hand.collision_primitives()
        (kind, _, size), = primitives[hand.palm_link]
        palm_radius = 0.5 * min(size[0], size[1]) if kind == "box" else float(size[0])
        joints = {j.name: j for j in hand.joints}
        reaches = []
        for finger in ("index", "middle", "ring", "little"):
            try:
                reach = sum(float(np.linalg.norm(joints[f"{finger}_{j}"].xyz)) for j in ("pip", "dip"))
                (kind, X_LG, size), = primitives[f"{finger}_distal"][:1]
            except KeyError as e:
                raise ValueError(f"hand '{hand.name}': finger '{finger}' lacks {e} for the grasp aperture") from None
            tip = size[1] / 2 + size[0] if kind == "capsule" else max(size) / 2
            reaches.append(reach + float(np.linalg.norm(X_LG[:3, 3])) + tip)
        return cls(float(palm_radius), float(max(reaches)))


@dataclass(frozen=True)
class AnchorTargetConfig:
    """Constants of the target (see the module docstring), metres unless stated."""

    clearance: float = 0.003  # delta: points this far above the tangent plane block the palm
    protrusion_scale: float = 0.01  # h_0
    span_softness: float = 0.1  # tau, a fraction of the aperture A
    com_scale: float = 1.5  # rho in palm radii
    ray_step: float = 0.001
    entry_depth: float = 0.004
    min_neighbours: int = 8


def analytic_target(points_O: np.ndarray, normals_O: np.ndarray, sdf, hand: HandGeometry | None = None,
                    config: AnchorTargetConfig | None = None, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Target s* (N,) in [0, 1] (0 outside M) and mask M (N,) bool of an object's surface points.

    `sdf`: an `SdfGrid` (or anything with `query(p (M,3)) -> (M,)`) of the same object.
    `scale` evaluates the object scaled by that factor about O (points, SDF), as a scaling
    augmentation would present it.
    """
    p = np.asarray(points_O, dtype=float) * scale
    n = np.asarray(normals_O, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or n.shape != p.shape:
        raise ValueError(f"analytic_target: points_O {p.shape} and normals_O {n.shape} must both be (N, 3)")
    if len(p) == 0:
        raise ValueError("analytic_target: points_O is empty")
    hand = hand if hand is not None else HandGeometry.from_hand()
    config = config if config is not None else AnchorTargetConfig()
    r, A = hand.palm_radius, hand.aperture
    norm = np.linalg.norm(n, axis=1)
    valid = np.isfinite(norm) & (norm > 1e-9) & np.isfinite(p).all(axis=1)
    n = np.where(valid[:, None], n / np.where(valid, norm, 1.0)[:, None], 0.0)
    p = np.where(np.isfinite(p), p, 0.0)

    d = p[None, :, :] - p[:, None, :]  # d[i, j] = p_j - p_i
    dist2 = (d ** 2).sum(-1)
    axial = np.einsum("ijk,ik->ij", d, n)
    lateral2 = dist2 - axial ** 2
    near = dist2 < r * r
    count = near.sum(1)
    w = near / count[:, None]
    mean = w @ p
    centred = p[None, :, :] - mean[:, None, :]
    cov = np.einsum("ij,ijk,ijl->ikl", w, centred, centred)
    lam = np.linalg.eigvalsh(cov)
    flatness = 1.0 - 3.0 * lam[:, 0] / np.maximum(lam.sum(1), 1e-18)

    blocking = (lateral2 < r * r) & (axial > config.clearance)
    height = np.where(blocking, axial, 0.0).max(1)
    g_clear = np.exp(-height / config.protrusion_scale)

    depths = config.ray_step * np.arange(1, int(np.ceil(1.5 * A / config.ray_step)) + 1)
    q = p[:, None, :] - depths[None, :, None] * n[:, None, :]
    inside = (scale * np.asarray(sdf.query(q.reshape(-1, 3) / scale))).reshape(q.shape[:2]) < 0.0
    entered = inside[:, depths <= config.entry_depth].any(1)
    last = np.where(inside.any(1), len(depths) - 1 - np.argmax(inside[:, ::-1], axis=1), 0)
    thickness = depths[last] + 0.5 * config.ray_step
    g_span = 1.0 / (1.0 + np.exp((thickness - A) / (config.span_softness * A)))

    rho = config.com_scale * r
    g_com = np.exp(-(np.cross(p, n) ** 2).sum(1) / (2.0 * rho * rho))

    mask = valid & entered & (count >= config.min_neighbours)
    target = g_clear * g_span * g_com * 0.5 * (1.0 + np.clip(flatness, 0.0, 1.0))
    return np.where(mask, target, 0.0), mask


def asset_target(asset, hand: HandGeometry | None = None, config: AnchorTargetConfig | None = None,
                 scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """`analytic_target` of an `ObjectAsset`'s points, normals and SDF grid."""
    return analytic_target(asset.points_O, asset.normals_O, asset.sdf, hand, config, scale)
