"""A PNG of a grasp, drawn with matplotlib from the hand's collision primitives and the
object mesh at their poses in the plant (no GPU or display needed: a `Figure` on the Agg
canvas, so the caller's pyplot backend, e.g. a notebook's inline one, is left alone)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from hand_models import HandSpec  # noqa: E402
from object_models import ObjectAsset  # noqa: E402

HAND_COLOR = (0.55, 0.6, 0.75)
OBJECT_COLOR = (0.85, 0.55, 0.25)


def hand_meshes_W(hand: HandSpec, X_WL: dict[str, np.ndarray]) -> list[trimesh.Trimesh]:
    """The hand's collision primitives as meshes in W, given each link's pose X_WL (4x4)."""
    meshes = []
    for link, primitives in hand.collision_primitives().items():
        for kind, X_LG, size in primitives:
            if kind == "box":
                mesh = trimesh.creation.box(extents=size)
            else:
                radius, length = size
                mesh = trimesh.creation.capsule(height=length, radius=radius, count=[8, 8])
            mesh.apply_transform(X_WL[link] @ X_LG)
            meshes.append(mesh)
    return meshes


def render_grasp_png(path: Path, hand: HandSpec, X_WL: dict[str, np.ndarray], asset: ObjectAsset,
                     X_WO: np.ndarray, title: str = "") -> Path:
    """Writes a two-view PNG of the hand and the object."""
    obj = asset.trimesh().copy()
    obj.apply_transform(X_WO)
    parts = [(m, HAND_COLOR) for m in hand_meshes_W(hand, X_WL)] + [(obj, OBJECT_COLOR)]
    vertices = np.concatenate([m.vertices for m, _ in parts])
    centre, radius = vertices.mean(axis=0), np.ptp(vertices, axis=0).max() / 2
    figure = Figure(figsize=(10, 5))
    FigureCanvasAgg(figure)
    for k, (elevation, azimuth) in enumerate(((25, -60), (10, 30))):
        axes = figure.add_subplot(1, 2, k + 1, projection="3d")
        for mesh, color in parts:
            axes.add_collection3d(Poly3DCollection(mesh.triangles, facecolors=color, edgecolors=color, linewidths=0.0,
                                                   alpha=0.9 if color == HAND_COLOR else 1.0,
                                                   shade=True))
        for axis, set_limits in zip(range(3), (axes.set_xlim, axes.set_ylim, axes.set_zlim)):
            set_limits(centre[axis] - radius, centre[axis] + radius)
        axes.set_box_aspect((1, 1, 1))
        axes.view_init(elev=elevation, azim=azimuth)
        axes.set_xlabel("x (m)"), axes.set_ylabel("y (m)"), axes.set_zlabel("z (m)")
    figure.suptitle(title)
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=110)
    return path
