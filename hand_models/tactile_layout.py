"""Where the taxels sit: grids of sensing points on the tactile links' collision surfaces.

`TactileLayout.from_hand(spec)` derives every taxel from the hand model (each tactile link's
one box or capsule collision primitive) and the sidecar's `tactile_layout` section, which says
only how many taxels and which face, once for the palm and once for all phalanges:

    tactile_layout:
      palm: {grid: [8, 8], face: "+z"}
      phalanx: {grid: [6, 4], face: "+z"}

`face` is a direction of the link frame L. On a box G it must be a box axis; the grid covers
that face, rows along the next box axis of G in cyclic order (x→y→z→x), columns along the one
after. On a capsule G (axis G's z) the grid covers the half of the surface facing `face`: rows
at equal arc-length steps along the capsule's profile from its -z pole to its +z pole (caps
included), columns at equal angles around the axis from the -e side to the +e side, where
e = z_G × d and d is `face` made perpendicular to the axis. Each taxel is the centre of its
cell. Frames: L the link frame, H the palm frame, T a taxel (at p_LT, outward normal n_L).
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from hand_models.kinematics import HandKinematics
from hand_models.spec import HandSpec

FACES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}
SECTIONS = ("palm", "phalanx")
ENTRY_KEYS = ("grid", "face")
_ALIGNED = 1e-6  # |cos| tolerance for "along a box axis" / "across the capsule axis"


@dataclass(frozen=True, eq=False)
class LinkTaxels:
    """The taxel grid of one link, arrays indexed [row, column].

    `kind` is the primitive it lies on ('box' | 'capsule'); `sheet_H` holds the grid's cell
    corners laid flat in the palm plane (x_H, y_H) at the zero joint pose, for pictures.
    """

    link: str
    kind: str
    grid: tuple[int, int]
    p_LT: np.ndarray  # (rows, cols, 3) taxel positions in L, on the collision surface
    n_L: np.ndarray  # (rows, cols, 3) outward unit surface normals, expressed in L
    sheet_H: np.ndarray  # (rows + 1, cols + 1, 2)


@dataclass(frozen=True, eq=False)
class TactileLayout:
    """All taxels of a hand: `links` in `HandSpec.tactile_links` order, and the same taxels
    flattened link after link, row-major within a link (the order of every (T,) array)."""

    hand: str
    links: tuple[LinkTaxels, ...]

    @classmethod
    def from_hand(cls, spec: HandSpec) -> "TactileLayout":
        """The layout the sidecar's `tactile_layout` section asks for on `spec`'s collision primitives."""
        src = f"hand '{spec.name}'"
        entries = _read_section(spec.tactile_layout, src)
        primitives = spec.collision_primitives()
        X_HL = HandKinematics(spec).link_poses(torch.eye(4, dtype=torch.float64),
                                               torch.zeros(spec.num_joints, dtype=torch.float64))
        X_HL = dict(zip(spec.link_names, X_HL.numpy()))  # at the zero joint pose
        links = []
        for link in spec.tactile_links:
            section = "palm" if link == spec.palm_link else "phalanx"
            grid, face = entries[section]
            what = f"{src} link '{link}' (tactile_layout.{section})"
            if len(primitives[link]) != 1:
                raise ValueError(f"{what}: needs exactly one box or capsule collision primitive, "
                                 f"found {[p[0] for p in primitives[link]]}")
            ((kind, X_LG, size),) = primitives[link]
            d_G = X_LG[:3, :3].T @ np.array(FACES[face], dtype=float)
            make = _box_taxels if kind == "box" else _capsule_taxels
            p_GT, n_G, sheet_G = make(size, d_G, grid, f"{what} face '{face}'")
            p_LT = p_GT @ X_LG[:3, :3].T + X_LG[:3, 3]
            n_L = n_G @ X_LG[:3, :3].T
            sheet_H = _flatten_sheet(X_HL[link] @ X_LG, sheet_G, grid)
            links.append(LinkTaxels(link, kind, grid, *(_readonly(a) for a in (p_LT, n_L, sheet_H))))
        return cls(spec.name, tuple(links))

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(t.link for t in self.links)

    @property
    def grid_shapes(self) -> tuple[tuple[int, int], ...]:
        return tuple(t.grid for t in self.links)

    @property
    def num_taxels(self) -> int:
        return len(self.link_row)

    @cached_property
    def link_row(self) -> np.ndarray:
        """(T,) index into `links` of each taxel's link."""
        return np.concatenate([np.full(r * c, i) for i, (r, c) in enumerate(self.grid_shapes)])

    @cached_property
    def p_LT(self) -> np.ndarray:
        """(T, 3) taxel positions, each in its own link's frame."""
        return np.concatenate([t.p_LT.reshape(-1, 3) for t in self.links])

    @cached_property
    def n_L(self) -> np.ndarray:
        """(T, 3) outward unit normals, each expressed in its own link's frame."""
        return np.concatenate([t.n_L.reshape(-1, 3) for t in self.links])

    def split(self, values, axis: int = -1) -> list:
        """Per-link grids of a per-taxel array: `values` has the taxel axis (length T) at
        `axis`; returns, in `links` order, arrays with that axis replaced by (rows, cols)."""
        values = np.asarray(values)
        axis = axis % values.ndim
        if values.shape[axis] != self.num_taxels:
            raise ValueError(f"tactile layout of '{self.hand}': expected {self.num_taxels} taxels on axis "
                             f"{axis}, got shape {values.shape}")
        before, after = (slice(None),) * axis, values.shape[axis + 1:]
        return [values[before + (slice(start, start + r * c),)].reshape(values.shape[:axis] + (r, c) + after)
                for start, (r, c) in zip(self._starts, self.grid_shapes)]

    @cached_property
    def _starts(self) -> list[int]:
        """Index of each link's first taxel in the flat order."""
        return [0] + list(np.cumsum([r * c for r, c in self.grid_shapes])[:-1])


def _read_section(section, src: str) -> dict[str, tuple[tuple[int, int], str]]:
    """{'palm' | 'phalanx': (grid, face)} from the sidecar section, every key checked."""
    if section is None:
        raise ValueError(f"{src}: the hand's sidecar has no 'tactile_layout' section")
    if not isinstance(section, Mapping):
        raise ValueError(f"{src} tactile_layout: expected a mapping with keys {list(SECTIONS)}")
    _check_keys(section, SECTIONS, f"{src} tactile_layout")
    entries = {}
    for name in SECTIONS:
        what = f"{src} tactile_layout.{name}"
        entry = section[name]
        if not isinstance(entry, Mapping):
            raise ValueError(f"{what}: expected a mapping with keys {list(ENTRY_KEYS)}")
        _check_keys(entry, ENTRY_KEYS, what)
        grid, face = entry["grid"], entry["face"]
        if (not isinstance(grid, Sequence) or isinstance(grid, str) or len(grid) != 2
                or not all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in grid)):
            raise ValueError(f"{what}.grid: expected two positive integers [rows, columns], got {grid!r}")
        if face not in FACES:
            raise ValueError(f"{what}.face: unknown face {face!r} (expected one of {list(FACES)})")
        entries[name] = (tuple(grid), face)
    return entries


def _check_keys(mapping: Mapping, expected: tuple[str, ...], what: str) -> None:
    unknown = sorted(set(mapping) - set(expected))
    missing = [k for k in expected if k not in mapping]
    if unknown:
        raise ValueError(f"{what}: unknown keys {unknown}")
    if missing:
        raise ValueError(f"{what}: missing keys {missing}")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _cell_centres(n: int) -> np.ndarray:
    return (np.arange(n) + 0.5) / n


def _box_taxels(size, d_G: np.ndarray, grid: tuple[int, int], what: str):
    """Taxels on the face of a box (G at its centre) whose outward normal is d_G: (p_GT, n_G,
    sheet), sheet = (the sensor's centre, row axis, column axis, row extent, column extent) in G."""
    k = int(np.argmax(np.abs(d_G)))
    if abs(abs(d_G[k]) - 1.0) > _ALIGNED:
        raise ValueError(f"{what}: not a face of its box (the direction is not along a box axis)")
    sign = np.sign(d_G[k])
    a, b = (k + 1) % 3, (k + 2) % 3
    half = np.asarray(size, dtype=float) / 2
    e = np.eye(3)

    def on_face(s, t):  # s, t in [0, 1] across the face, along axes a and b
        return (sign * half[k] * e[k] + ((2 * s - 1) * half[a])[..., None] * e[a]
                + ((2 * t - 1) * half[b])[..., None] * e[b])

    s, t = np.meshgrid(_cell_centres(grid[0]), _cell_centres(grid[1]), indexing="ij")
    p_GT = on_face(s, t)
    n_G = np.broadcast_to(sign * e[k], p_GT.shape).copy()
    sheet = (sign * half[k] * e[k], e[a], e[b], 2 * half[a], 2 * half[b])
    return p_GT, n_G, sheet


def _capsule_taxels(size, d_G: np.ndarray, grid: tuple[int, int], what: str):
    """Taxels on the half of a capsule (axis G's z, centre at G) that faces d_G; returns as
    `_box_taxels` does."""
    radius, length = size
    axis = np.array([0.0, 0.0, 1.0])
    across = d_G - d_G[2] * axis
    if np.linalg.norm(across) < _ALIGNED:
        raise ValueError(f"{what}: the direction is along the capsule's axis, so no half of it faces there")
    d = across / np.linalg.norm(across)
    e = np.cross(axis, d)
    rows, cols = grid
    cap = np.pi * radius / 2  # arc length of one cap's profile, pole to rim
    s = _cell_centres(rows) * (length + 2 * cap)  # arc length along the profile from the -z pole
    phi = (_cell_centres(cols) - 0.5) * np.pi  # angle around the axis from d
    # Profile point: elevation beta of the surface normal over the axis-perpendicular plane.
    beta = np.where(s < cap, s / radius - np.pi / 2,
                    np.where(s > cap + length, (s - cap - length) / radius, 0.0))
    z = np.clip(s - cap, 0.0, length) - length / 2  # centre of the sphere (or cylinder point) on the axis
    radial = np.cos(phi)[:, None] * d + np.sin(phi)[:, None] * e  # (cols, 3)
    n_G = (np.cos(beta)[:, None, None] * radial[None, :, :] + np.sin(beta)[:, None, None] * axis)
    p_GT = z[:, None, None] * axis + radius * n_G
    sheet = (radius * d, axis, e, length + 2 * radius, 2 * radius)
    return p_GT, n_G, sheet


def _flatten_sheet(X_HG: np.ndarray, sheet, grid: tuple[int, int]) -> np.ndarray:
    """Cell corners (rows + 1, cols + 1, 2) of the grid laid flat in the palm plane at true
    size: centred on the sensor's centre, rows along its row axis and columns along its
    column axis, both projected onto (x_H, y_H), the column axis made perpendicular."""
    p_GC, row_G, col_G, row_length, col_length = sheet
    centre = (X_HG[:3, :3] @ p_GC + X_HG[:3, 3])[:2]
    row, col = (X_HG[:3, :3] @ row_G)[:2], (X_HG[:3, :3] @ col_G)[:2]
    if np.linalg.norm(row) < _ALIGNED:  # the row axis is along z_H: orient by the columns
        row = np.array([col[1], -col[0]])
    row = row / np.linalg.norm(row)
    perpendicular = np.array([-row[1], row[0]])
    col = perpendicular if perpendicular @ col >= 0 else -perpendicular
    s = (np.linspace(0.0, 1.0, grid[0] + 1) - 0.5) * row_length
    t = (np.linspace(0.0, 1.0, grid[1] + 1) - 0.5) * col_length
    return centre + s[:, None, None] * row + t[None, :, None] * col
