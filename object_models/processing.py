"""From a source's raw mesh and convex pieces to the products of one object.

The object frame O has its origin at the centre of mass and the source's axes (z up).
Products written into an entry folder: `mesh.obj`, `pieces/piece_NNN.obj`, `sdf.npz`,
`surface.npz` (points_O, normals_O) and `properties.json` (mass, I_OOo_O, provenance).
Mass and inertia follow the protocol: uniform density DENSITY, mass clamped, and the inertia
of that uniform body scaled to the clamped mass. The point cloud's seed is the crc32 of the id.
"""

import json
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from object_models.errors import ObjectError
from object_models.geometry import convex_hull, edge_defects
from object_models.sdf import SdfGrid
from object_models.surface import surface_cloud

PROCESSING_VERSION = 2
DENSITY = 500.0  # kg/m^3, the protocol's
MASS_MIN, MASS_MAX = 0.02, 0.5  # kg, the protocol's clamp
MIN_VOLUME = 1e-9  # m^3 (1 mm^3): a smaller mesh is an error, a smaller convex piece a dropped sliver

MESH_FILE = "mesh.obj"
PIECES_DIR = "pieces"
SDF_FILE = "sdf.npz"
SURFACE_FILE = "surface.npz"
PROPERTIES_FILE = "properties.json"


@dataclass
class RawObject:
    """A source's output, in its own frame (metres, z up): a watertight mesh and its convex pieces."""

    mesh: trimesh.Trimesh
    convex_pieces: list[trimesh.Trimesh]
    provenance: dict = field(default_factory=dict)  # JSON-ready notes: scale, repairs, params


def clamped_mass(volume: float, density: float = DENSITY, mass_min: float = MASS_MIN,
                 mass_max: float = MASS_MAX) -> float:
    """The protocol's mass: ``density`` * volume clamped to [``mass_min``, ``mass_max``] kg
    (protocol v1's: DENSITY, MASS_MIN, MASS_MAX)."""
    return float(np.clip(density * volume, mass_min, mass_max))


def validate_mesh(object_id: str, mesh: trimesh.Trimesh) -> None:
    """Raise ObjectError unless the mesh has finite vertices, is watertight and has volume."""
    if len(mesh.faces) == 0:
        raise ObjectError(f"object '{object_id}': mesh has no faces")
    if not np.all(np.isfinite(mesh.vertices)):
        bad = int(np.sum(~np.isfinite(mesh.vertices).all(axis=1)))
        raise ObjectError(f"object '{object_id}': mesh has {bad} non-finite vertices")
    open_edges, nonmanifold_edges = edge_defects(mesh)
    if open_edges or nonmanifold_edges:
        raise ObjectError(
            f"object '{object_id}': mesh is not watertight "
            f"({open_edges} open edges, {nonmanifold_edges} non-manifold edges)"
        )
    if not mesh.is_winding_consistent:
        raise ObjectError(f"object '{object_id}': mesh faces are not consistently wound")
    if not mesh.volume > MIN_VOLUME:
        raise ObjectError(f"object '{object_id}': mesh volume {mesh.volume:.3g} m^3 is not positive (over 1 mm^3)")


def _convex_pieces(object_id: str, pieces: list[trimesh.Trimesh], p_SOo: np.ndarray) -> list[trimesh.Trimesh]:
    """The pieces' convex hulls moved into O, slivers dropped."""
    hulls = [convex_hull(p.vertices - p_SOo) for p in pieces if len(p.vertices) >= 4]
    hulls = [h for h in hulls if h.is_volume and h.volume > MIN_VOLUME]
    if not hulls:
        raise ObjectError(f"object '{object_id}': no convex piece has volume")
    return hulls


def process(object_id: str, raw: RawObject, out_dir: Path) -> None:
    """Validate `raw`, move its origin to the COM and write every product into `out_dir`."""
    mesh = raw.mesh.copy()
    validate_mesh(object_id, mesh)
    p_SOo = mesh.center_mass.copy()  # COM in the source frame S
    mesh.apply_translation(-p_SOo)
    pieces = _convex_pieces(object_id, raw.convex_pieces, p_SOo)
    volume = float(mesh.volume)
    mass = clamped_mass(volume)
    # trimesh's inertia is about the COM in the mesh axes, for its unit density.
    I_OOo_O = mesh.moment_inertia / mesh.density * (mass / volume)
    rng = np.random.default_rng(zlib.crc32(object_id.encode()))
    points_O, normals_O = surface_cloud(mesh, rng)

    mesh.export(out_dir / MESH_FILE, file_type="obj", include_normals=False, include_texture=False)
    (out_dir / PIECES_DIR).mkdir()
    for i, piece in enumerate(pieces):
        piece.export(out_dir / PIECES_DIR / f"piece_{i:03d}.obj", file_type="obj", include_normals=False)
    SdfGrid.from_mesh(mesh).save(out_dir / SDF_FILE)
    with open(out_dir / SURFACE_FILE, "wb") as f:
        np.savez(f, points_O=points_O, normals_O=normals_O)
    properties = {
        "volume": volume,
        "mass": mass,
        "I_OOo_O": I_OOo_O.tolist(),
        "p_SOo": p_SOo.tolist(),
        "num_convex_pieces": len(pieces),
        "provenance": raw.provenance,
    }
    (out_dir / PROPERTIES_FILE).write_text(json.dumps(properties, indent=1))
