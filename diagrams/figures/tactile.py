"""Tactile signatures as a PNG in the style of the paper's Fig. 6: the 16 sensors laid flat
in the hand's layout, warmer colours for higher pressure, one panel per grasp."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from hand_models.tactile_layout import TactileLayout
from learned.tactile.reading import TactileReading

COLORMAP = "inferno"
SHRINK = 0.92  # each sensor drawn at this scale about its centre, leaving gaps between links


def render_tactile_png(path: Path, layout: TactileLayout, readings: Sequence[TactileReading],
                       titles: Sequence[str] | None = None) -> Path:
    """Writes one panel per reading and a shared colour bar (N/cm^2), and returns the path.

    Each sensor's grid is drawn at true size where its link lies at the zero joint pose
    (`LinkTaxels.sheet_H`), seen from the palmar side: fingers up (+x_H), the palm's grid in
    the middle and each finger's phalanges as a column of grids above it.
    """
    if not readings:
        raise ValueError("render_tactile_png: no readings")
    titles = list(titles) if titles is not None else [f"grasp {i}" for i in range(len(readings))]
    if len(titles) != len(readings):
        raise ValueError(f"render_tactile_png: {len(readings)} readings but {len(titles)} titles")
    for k, reading in enumerate(readings):
        if reading.link_names != layout.link_names:
            raise ValueError(f"render_tactile_png: reading {k} ({titles[k]!r}) has links {list(reading.link_names)}, "
                             f"not the layout's {list(layout.link_names)}")
    top = max(float(np.max(r.pressure)) for r in readings)
    norm = Normalize(vmin=0.0, vmax=top if top > 0.0 else 1.0)
    cmap = matplotlib.colormaps[COLORMAP]
    columns = min(len(readings), 4)
    rows = -(-len(readings) // columns)
    figure = Figure(figsize=(3.2 * columns + 1.0, 4.0 * rows))
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    corners = np.concatenate([t.sheet_H.reshape(-1, 2) for t in layout.links])
    for ax, reading, title in zip(axes, readings, titles):
        ax.set_facecolor((0.82, 0.82, 0.85))
        for taxels, grid in zip(layout.links, reading.pressure_grids):
            centre = taxels.sheet_H.reshape(-1, 2).mean(axis=0)
            sheet = centre + SHRINK * (taxels.sheet_H - centre)
            # Palmar view: x_H up, and y_H to the left (z_H toward the viewer).
            ax.pcolormesh(-sheet[..., 1], sheet[..., 0], grid, cmap=cmap, norm=norm,
                          edgecolors=(0.3, 0.3, 0.3), linewidth=0.2)
        margin = 0.01
        ax.set_xlim(-corners[:, 1].max() - margin, -corners[:, 1].min() + margin)
        ax.set_ylim(corners[:, 0].min() - margin, corners[:, 0].max() + margin)
        ax.set_aspect("equal")
        ax.set_xticks([]), ax.set_yticks([])
        ax.set_title(f"{title}\nmax {np.max(reading.pressure):.2f} N/cm²", fontsize=9)
    for ax in axes[len(readings):]:
        ax.set_visible(False)
    mappable = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    figure.colorbar(mappable, ax=list(axes[:len(readings)]), label="pressure (N/cm²)", shrink=0.8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    return path
