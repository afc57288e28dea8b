"""A palm-anchor field as a PNG in the style of the paper's Fig. 1: the object's points coloured
by score (colour bar, higher is better), the sampled anchors marked."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

COLORMAP = "viridis"


def render_anchor_png(path, panels: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
                      titles: Sequence[str] | None = None, elevation: float = 25.0, azimuth: float = -60.0) -> Path:
    """Writes one 3-D panel per (points_O (N,3), scores (N,), anchor indices (K,)) and a shared
    colour bar over [0, 1]; anchors are dark rings. Returns the path."""
    if not panels:
        raise ValueError("render_anchor_png: no panels")
    titles = list(titles) if titles is not None else [f"object {i}" for i in range(len(panels))]
    if len(titles) != len(panels):
        raise ValueError(f"render_anchor_png: {len(panels)} panels but {len(titles)} titles")
    columns = min(len(panels), 3)
    rows = -(-len(panels) // columns)
    figure = Figure(figsize=(4.0 * columns + 1.0, 4.0 * rows))
    norm = Normalize(0.0, 1.0)
    scatter = None
    for k, ((points, scores, anchors), title) in enumerate(zip(panels, titles)):
        points, scores = np.asarray(points, float), np.asarray(scores, float)
        if points.ndim != 2 or points.shape[1] != 3 or scores.shape != (len(points),):
            raise ValueError(f"render_anchor_png: panel {k} ({title!r}) needs points (N, 3) and scores (N,), "
                             f"got {points.shape} and {scores.shape}")
        anchors = np.asarray(anchors, dtype=int).reshape(-1)
        ax = figure.add_subplot(rows, columns, k + 1, projection="3d", computed_zorder=False)  # anchors on top
        scatter = ax.scatter(*points.T, c=scores, cmap=COLORMAP, norm=norm, s=6, depthshade=False)
        if len(anchors):
            ax.scatter(*points[anchors].T, s=140, facecolors="none", edgecolors="black", linewidths=1.8, zorder=3,
                       linestyle="--", depthshade=False)
            ax.scatter(*points[anchors].T, s=18, c="black", depthshade=False, zorder=4)
        span = (points.max(0) - points.min(0)).max() / 2
        centre = (points.max(0) + points.min(0)) / 2
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
            setter(c - span, c + span)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elevation, azim=azimuth)
        ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
        ax.set_title(title, fontsize=9)
    figure.colorbar(scatter, ax=figure.axes, shrink=0.7, label="palm-anchor score (higher is better)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    return path


def render_asset_anchors(path, assets, model=None, beta: float = 10.0, k: int = 8, seed: int = 0) -> Path:
    """Fig. 1 for `ObjectAsset`s: Where2Grasp scores of each asset's points and k anchors drawn
    with Pr(i) ∝ exp(beta s_i) (`model` defaults to the shipped weights)."""
    import torch

    from learned.where2grasp.model import Where2Grasp, sample_anchors

    model = model if model is not None else Where2Grasp.from_pretrained()
    generator = torch.Generator().manual_seed(seed)
    panels = []
    for asset in assets:
        s = model.predict(asset.points_O)
        panels.append((asset.points_O, s, sample_anchors(s, beta, k, generator).numpy()))
    return render_anchor_png(path, panels, [a.id for a in assets])
