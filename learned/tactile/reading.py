"""One reading of every taxel of the hand, flat and per link."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hand_models.tactile_layout import TactileLayout


@dataclass(frozen=True, eq=False)
class TactileReading:
    """One reading of every taxel: `pressure` (T,) in N/cm^2 and contact normals `n_O` (T, 3)
    (the object's outward normal at each taxel, in O; meaningful where the pressure is
    nonzero, and zero where a hand reports no normals), flat in the layout's taxel order; and
    the same per link, in `link_names` (= `HandSpec.tactile_links`) order, as (rows, cols) and
    (rows, cols, 3) grids."""

    link_names: tuple[str, ...]
    pressure: np.ndarray
    n_O: np.ndarray
    pressure_grids: tuple[np.ndarray, ...]
    normal_grids: tuple[np.ndarray, ...]

    @classmethod
    def from_taxels(cls, layout: TactileLayout, pressure, n_O=None) -> TactileReading:
        """A reading from flat per-taxel arrays, pressure (T,) and n_O (T, 3) (default: zeros,
        for a hand that reports pressures only)."""
        pressure = np.asarray(pressure, dtype=float)
        if pressure.shape != (layout.num_taxels,):
            raise ValueError(f"tactile reading: pressure must have shape ({layout.num_taxels},), got {pressure.shape}")
        n_O = np.zeros((len(pressure), 3)) if n_O is None else np.asarray(n_O, dtype=float)
        return cls(layout.link_names, pressure, n_O, tuple(layout.split(pressure)),
                   tuple(layout.split(n_O, axis=-2)))
