"""ObjectAsset: the processed products of one object, read from its cache entry."""

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from object_models import processing
from object_models.sdf import SdfGrid


@dataclass(frozen=True, eq=False)
class ObjectAsset:
    """One processed object, everything in its frame O (origin at the COM, z up, metres)."""

    id: str
    source: str
    category: str
    split: str
    mesh_path: Path  # watertight OBJ in O
    convex_piece_paths: list[Path]  # convex OBJs in O, for Drake `Convex` point contact
    volume: float  # m^3, of the watertight mesh
    mass: float  # kg
    I_OOo_O: np.ndarray  # (3,3) rotational inertia about the COM Oo, expressed in O, kg m^2
    sdf: SdfGrid
    points_O: np.ndarray  # (N,3) surface points, N = 1024
    normals_O: np.ndarray  # (N,3) unit outward normals at points_O
    provenance: dict  # how the source made it: scale, repairs, parameters

    @classmethod
    def read(cls, entry: Path, object_id: str, category: str, split: str) -> "ObjectAsset":
        properties = json.loads((entry / processing.PROPERTIES_FILE).read_text())
        with np.load(entry / processing.SURFACE_FILE) as surface:
            points_O, normals_O = surface["points_O"], surface["normals_O"]
        return cls(
            id=object_id,
            source=object_id.split("/", 1)[0],
            category=category,
            split=split,
            mesh_path=entry / processing.MESH_FILE,
            convex_piece_paths=sorted((entry / processing.PIECES_DIR).glob("piece_*.obj")),
            volume=properties["volume"],
            mass=properties["mass"],
            I_OOo_O=np.array(properties["I_OOo_O"]),
            sdf=SdfGrid.load(entry / processing.SDF_FILE),
            points_O=points_O,
            normals_O=normals_O,
            provenance=properties["provenance"],
        )

    def mesh_with_normals_path(self) -> Path:
        """The watertight mesh with vertex normals, which VTK rendering needs: written beside
        ``mesh_path`` (``mesh_normals.obj``) on first use."""
        path = self.mesh_path.with_name("mesh_normals.obj")
        if not path.is_file():
            partial = path.with_name(f".{path.name}.{os.getpid()}")
            self.trimesh().export(partial, file_type="obj", include_normals=True, include_texture=False)
            os.replace(partial, path)
        return path

    def trimesh(self) -> trimesh.Trimesh:
        """The watertight mesh in O."""
        return trimesh.load_mesh(self.mesh_path, file_type="obj", process=False)
