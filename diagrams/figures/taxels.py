"""Taxels in Meshcat, coloured by pressure (the inferno map of the tactile figure)."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from pydrake.perception import BaseField, Fields, PointCloud

from diagrams.figures.tactile import COLORMAP
from hand_models.tactile_layout import TactileLayout
from learned.tactile.reading import TactileReading

TAXEL_PATH = "tactile/taxels"


def show_taxels(meshcat, layout: TactileLayout, reading: TactileReading, X_WL: dict[str, np.ndarray],
                point_size: float = 0.004) -> None:
    """Draws every taxel at its place in W (links at X_WL, 4x4), coloured by its pressure
    relative to the reading's largest (dark: none)."""
    p_WT = []
    for taxels in layout.links:
        X = X_WL[taxels.link]
        p_WT.append(taxels.p_LT.reshape(-1, 3) @ X[:3, :3].T + X[:3, 3])
    p_WT = np.concatenate(p_WT)
    scale = max(float(reading.pressure.max()), 1e-12)
    rgb = colormaps[COLORMAP](np.clip(reading.pressure / scale, 0.0, 1.0))[:, :3]
    cloud = PointCloud(len(p_WT), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = p_WT.T
    cloud.mutable_rgbs()[:] = (255 * rgb.T).astype(np.uint8)
    meshcat.SetObject(TAXEL_PATH, cloud, point_size=point_size)
