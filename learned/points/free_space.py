"""What a depth camera says about the space around an object: the free-space test of depth-based
grasp planners, from the observation alone (no object model).

Along each camera ray, space in front of the observed depth is free (the camera saw through
it), and so is every ray with no return. Space behind the observed surface was never seen: it
is taken as occupied up to ``shadow_depth`` behind the surface, the object's assumed thickness
(`shadow_depth_of`: as deep as the object is narrow across the view), and free beyond, where
fingers reach around an object's back. With several views a point is free when any view saw it
free (space carving).

`DepthView` holds one camera's depth image (or one made from a cloud and its viewpoint,
`DepthView.from_cloud`), its intrinsics and its pose X_FC in the cloud's frame F;
`FreeSpace` evaluates the occupied depth of points or spheres in torch, differentiably in the
points' positions (the image is looked up at the nearest pixel of a sphere's centre).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

SURFACE_TOLERANCE = 0.002  # m: within this of the observed surface a point counts as on it, not behind it
NO_RETURN = np.inf  # the depth of a pixel that saw nothing
# Of a view's shadow depth: how far behind its centroid the cloud frame K lies (`seen_centre`). Chosen on the first 20
# selection-holdout objects (benchmarks/partial_view_sr.py --split selection): one view 64.4% at 0,
# 73.1% at 0.25, 66.2% at 0.5; two views 75.0% at 0, 75.6% at 0.25.
VIEW_CENTRE_OFFSET = 0.25


def shadow_depth_of(points_C: np.ndarray) -> float:
    """The assumed thickness (m) of an object behind its visible surface: the smaller extent of
    its visible points (N, 3), in the camera frame C, across the view (along x and y of C)."""
    points_C = np.asarray(points_C, float)
    return float(np.min(np.ptp(points_C[:, :2], axis=0)))


def behind_view(p_FS: np.ndarray, p_FC: np.ndarray, shadow_depth: np.ndarray, offset: float) -> np.ndarray:
    """Per view, the point (V, 3) in F ``offset`` times its ``shadow_depth`` (V,) behind its
    cloud's centroid ``p_FS`` (V, 3), along the ray from its camera at ``p_FC`` (V, 3)."""
    p_FS, p_FC = np.atleast_2d(np.asarray(p_FS, float)), np.atleast_2d(np.asarray(p_FC, float))
    ray = p_FS - p_FC
    return p_FS + offset * np.asarray(shadow_depth, float).reshape(-1, 1) * ray / np.linalg.norm(ray, axis=1,
                                                                                             keepdims=True)


def seen_centre(points_F: np.ndarray, views: tuple[DepthView, ...], offset: float) -> np.ndarray:
    """An estimate (3,) in F of the centre of an object: without views the centroid of its
    points (N, 3); with them, since a camera sees the near side of an object only, the mean over
    the views of each view's centroid ``p_FS`` moved away from its camera, along the ray to it, by
    ``offset`` times that view's shadow depth (`behind_view`)."""
    if not views:
        return np.asarray(points_F, float).mean(axis=0)
    return behind_view(np.array([v.p_FS for v in views]), np.array([np.asarray(v.X_FC, float)[:3, 3] for v in views]),
                       np.array([v.shadow_depth for v in views]), offset).mean(axis=0)


@dataclasses.dataclass(frozen=True)
class DepthView:
    """One depth camera's view of the object: ``depth`` (H, W) in metres along the optical axis
    (+z of the camera frame C; non-finite or non-positive: no return), the pinhole
    ``intrinsics`` (fx, fy, cx, cy) in pixels (pixel (u, v) = (fx x / z + cx, fy y / z + cy)),
    ``X_FC`` (4, 4) the camera's pose in the cloud's frame F, ``shadow_depth`` (m), and ``p_FS``
    (3,) the centroid of the object's cloud from this view alone (as the cloud is sampled)."""

    depth: np.ndarray
    intrinsics: tuple[float, float, float, float]
    X_FC: np.ndarray
    shadow_depth: float
    p_FS: np.ndarray

    def __post_init__(self):
        depth, X_FC = np.asarray(self.depth), np.asarray(self.X_FC, float)
        if depth.ndim != 2 or min(depth.shape) == 0:
            raise ValueError(f"depth view: depth must be an image (H, W), got shape {depth.shape}")
        if len(self.intrinsics) != 4 or not all(np.isfinite(self.intrinsics)) or min(self.intrinsics[:2]) <= 0:
            raise ValueError(f"depth view: intrinsics must be (fx, fy, cx, cy) with fx, fy > 0, got {self.intrinsics}")
        if X_FC.shape != (4, 4) or not np.all(np.isfinite(X_FC)) or \
                not np.allclose(X_FC[:3, :3] @ X_FC[:3, :3].T, np.eye(3), atol=1e-6):
            raise ValueError("depth view: X_FC must be a finite rigid transform (4, 4)")
        if not (np.isfinite(self.shadow_depth) and self.shadow_depth >= 0):
            raise ValueError(f"depth view: shadow_depth must be finite and non-negative, got {self.shadow_depth}")
        if np.shape(self.p_FS) != (3,) or not np.all(np.isfinite(self.p_FS)):
            raise ValueError(f"depth view: p_FS must be 3 finite numbers, got {self.p_FS}")

    def moved(self, p_FK: np.ndarray) -> DepthView:
        """The same view in the frame K = F shifted to ``p_FK`` (same axes): X_KC."""
        X_KC = np.array(self.X_FC, float)
        X_KC[:3, 3] -= np.asarray(p_FK, float)
        return dataclasses.replace(self, X_FC=X_KC, p_FS=np.asarray(self.p_FS, float) - p_FK)

    @classmethod
    def from_cloud(cls, points_F: np.ndarray, viewpoint_F: np.ndarray, pixels: int = 64) -> DepthView:
        """The view a camera at ``viewpoint_F`` had of a cloud it captured (points (N, 3) in F),
        rendered back as a ``pixels``-square depth image looking at the cloud's centroid: each
        point marks its pixel with its depth (the nearest wins), and a pixel with no point takes
        the nearest depth of its 8 neighbours, which closes the gaps between points (and widens
        the silhouette by a pixel). A ValueError names a viewpoint inside the cloud's extent."""
        points_F, p_FC = np.asarray(points_F, float), np.asarray(viewpoint_F, float)
        centre = points_F.mean(axis=0)
        z_C = centre - p_FC
        if np.linalg.norm(z_C) < np.max(np.linalg.norm(points_F - centre, axis=1)):
            raise ValueError(f"viewpoint {p_FC.tolist()}: inside the cloud's extent (a camera sees it from outside)")
        z_C /= np.linalg.norm(z_C)
        up = np.array([0.0, 0.0, 1.0]) if abs(z_C[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
        x_C = np.cross(z_C, up)
        x_C /= np.linalg.norm(x_C)
        R_FC = np.column_stack([x_C, np.cross(z_C, x_C), z_C])
        points_C = (points_F - p_FC) @ R_FC
        if np.any(points_C[:, 2] <= 0):
            raise ValueError(f"viewpoint {p_FC.tolist()}: some points lie behind it")
        slope = points_C[:, :2] / points_C[:, 2:]
        half_width = 1.02 * np.max(np.abs(slope))
        f = (pixels - 1) / (2 * half_width)
        c = (pixels - 1) / 2
        u, v = np.rint(f * slope[:, 0] + c).astype(int), np.rint(f * slope[:, 1] + c).astype(int)
        depth = np.full((pixels, pixels), NO_RETURN)
        np.minimum.at(depth, (v, u), points_C[:, 2])
        padded = np.pad(depth, 1, constant_values=NO_RETURN)
        neighbours = np.min([padded[1 + dv: 1 + dv + pixels, 1 + du: 1 + du + pixels]
                             for dv in (-1, 0, 1) for du in (-1, 0, 1)], axis=0)
        depth = np.where(np.isfinite(depth), depth, neighbours)
        X_FC = np.eye(4)
        X_FC[:3, :3], X_FC[:3, 3] = R_FC, p_FC
        return cls(depth, (f, f, c, c), X_FC, shadow_depth_of(points_C), centre)


class FreeSpace:
    """The occupied depth of points against one or more `DepthView`s (see the module doc), as
    torch tensors of ``dtype`` on ``device``."""

    def __init__(self, views: tuple[DepthView, ...], dtype: torch.dtype = torch.float32, device=None):
        if not views:
            raise ValueError("free space: needs at least one depth view")
        self.views = views

        def tensor(a):
            return torch.as_tensor(np.asarray(a, float), dtype=dtype, device=device)

        self.depth = [tensor(np.where(np.isfinite(v.depth) & (v.depth > 0), v.depth, np.nan)) for v in views]
        X_CF = [np.linalg.inv(np.asarray(v.X_FC, float)) for v in views]
        self.R_CF = [tensor(X[:3, :3]) for X in X_CF]
        self.p_CF = [tensor(X[:3, 3]) for X in X_CF]

    def occupied_depth(self, p_FQ: torch.Tensor, radius: torch.Tensor | float = 0.0) -> torch.Tensor:
        """How deep (B, N), in m, spheres of ``radius`` (N,) (or points: 0) centred at p_FQ (B, N, 3)
        reach into the space every view left unseen: along the ray of each centre's pixel, the
        overlap of [z - r, z + r] with the occupied shadow [d, d + shadow_depth] behind the
        observed depth d (0 where there is none), the smallest over the views."""
        radius = torch.as_tensor(radius, dtype=p_FQ.dtype, device=p_FQ.device)
        occupied = None
        for view, depth, R_CF, p_CF in zip(self.views, self.depth, self.R_CF, self.p_CF):
            p_CQ = p_FQ @ R_CF.T + p_CF
            z = p_CQ[..., 2]
            fx, fy, cx, cy = view.intrinsics
            with torch.no_grad():
                safe_z = z.clamp(min=1e-6)
                u = torch.round(fx * p_CQ[..., 0] / safe_z + cx)
                v = torch.round(fy * p_CQ[..., 1] / safe_z + cy)
                height, width = depth.shape
                seen = (z > 1e-6) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
                d = depth[v.clamp(0, height - 1).long(), u.clamp(0, width - 1).long()]
                behind = seen & torch.isfinite(d)
                d = torch.where(behind, d, torch.zeros_like(d))
            s = z - d - SURFACE_TOLERANCE
            overlap = torch.minimum(s + radius, view.shadow_depth - s + radius).clamp(min=0.0)
            overlap = torch.where(behind, overlap, torch.zeros_like(overlap))
            occupied = overlap if occupied is None else torch.minimum(occupied, overlap)
        return occupied
