"""A PNG of a grasp, drawn with matplotlib from the hand's collision primitives and the
object mesh (no GPU or display needed: a `Figure` on the Agg canvas, so the caller's pyplot
backend, e.g. a notebook's inline one, is left alone).

Every grasp figure is drawn in the object frame O (the protocol's frame for grasps: the
object at the origin, upright, whatever its pose in the plant), and its title names the
frame, so a pre-grasp figure (the open hand at q) and a closed one (the hand at the end of
closing) can be laid side by side.
"""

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
FRAME = "O"  # the frame every grasp figure is drawn in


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


def grasp_meshes_O(hand: HandSpec, X_WL: dict[str, np.ndarray], asset: ObjectAsset,
                   X_WO: np.ndarray) -> tuple[list[trimesh.Trimesh], trimesh.Trimesh]:
    """(hand meshes, object mesh) in O, from the links' poses X_WL and the object's X_WO (4x4)
    in any frame W: each link at X_OL = X_WO^-1 X_WL, the object at the origin."""
    X_OW = np.linalg.inv(np.asarray(X_WO, dtype=float))
    return hand_meshes_W(hand, {link: X_OW @ X for link, X in X_WL.items()}), asset.trimesh().copy()


def grasp_figure(hand: HandSpec, X_WL: dict[str, np.ndarray], asset: ObjectAsset, X_WO: np.ndarray,
                 title: str = "") -> Figure:
    """A two-view figure of the hand and the object in O (`grasp_meshes_O`), titled ``title``
    with the frame named at the end of its first line, e.g. ``closed grasp (frame O)``."""
    hand_meshes, obj = grasp_meshes_O(hand, X_WL, asset, X_WO)
    parts = [(m, HAND_COLOR) for m in hand_meshes] + [(obj, OBJECT_COLOR)]
    vertices = np.concatenate([m.vertices for m, _ in parts])
    lower, upper = vertices.min(axis=0), vertices.max(axis=0)  # a cube about the bounding box: all of it in view
    centre, radius = (lower + upper) / 2, (upper - lower).max() / 2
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
        axes.set_xlabel(f"x_{FRAME} (m)"), axes.set_ylabel(f"y_{FRAME} (m)"), axes.set_zlabel(f"z_{FRAME} (m)")
    figure.suptitle(frame_title(title), fontsize=10)
    figure.tight_layout()
    return figure


def frame_title(title: str) -> str:
    """``title`` with the figures' frame named at the end of its first line."""
    first, newline, rest = title.partition("\n")
    return f"{first} (frame {FRAME})".lstrip() + newline + rest


def render_grasp_png(path: Path, hand: HandSpec, X_WL: dict[str, np.ndarray], asset: ObjectAsset,
                     X_WO: np.ndarray, title: str = "") -> Path:
    """Writes `grasp_figure` as a PNG and returns its path."""
    path = Path(path)
    grasp_figure(hand, X_WL, asset, X_WO, title).savefig(path, dpi=110)
    return path
