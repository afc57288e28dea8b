"""The repair of a user's own mesh: the smallest repair that gives a watertight mesh near the file.

Scanned and CAD meshes come with defects a user expects to be repaired: a few open edges where
a triangle or a small patch is missing, vertices split along texture seams (an OBJ's faces then
share no vertex), non-manifold edges, several overlapping shells. `repair_user_mesh` tries, in
this order, and takes the first that passes `processing.validate_mesh` (see `METHODS`):

1. ``scan repair``: `ycb.repair`, the library scans' repair (merge vertices, drop degenerate and
   back-to-back faces and closed debris, fill holes trimesh can fill, fuse closed components).
   Every mesh that was accepted before this module is accepted by this step, as it was;
2. ``none``: the file as read, where it is valid and the scan repair broke it (dropping a
   zero-area triangle can open a hole of zero area);
3. ``merge seams``: vertices merged by position alone (ignoring texture coordinates and
   normals), then the scan repair;
4. ``fill holes``: MeshFix (`pymeshfix`) on each connected piece after merging seams: holes
   filled, self-intersections and non-manifold parts removed; closed pieces fused by exact union.

Steps 3-4 must stay within ``DISTANCE_BOUND`` (1% of the largest extent) of the file: the
Hausdorff-like distance `surface_distance` (the larger of the two one-sided maxima over seeded
points sampled on each surface, and their vertices) of the repaired mesh to the mesh as read.
A mesh that no step makes valid within the bound is refused, naming what each step gave.
No voxel or octree remesh is tried: at the bound's resolution it gives meshes of 10^5-10^6
triangles in tens of seconds, and it drops inner surfaces, which this distance counts.
The `Repair` record goes into
the object's properties (provenance ``repair``) and is printed.
"""

import contextlib
import os
import sys
from dataclasses import asdict, dataclass

import numpy as np
import trimesh

from object_models import ycb
from object_models.errors import ObjectError
from object_models.geometry import edge_defects, union
from object_models.processing import validate_mesh

DISTANCE_BOUND = 0.01  # of the largest extent: a repaired mesh stays within 1% of it (1 mm at 10 cm)
SAMPLES = 4096  # surface points per mesh for the distance (seeded)
METHODS = ("scan repair", "none", "merge seams", "fill holes")
REPAIR_VERSION = 1  # in the user meshes' cache digest: bump when a step changes


@dataclass(frozen=True)
class Repair:
    """How a user's mesh was made watertight: ``method`` (one of METHODS), the distance (m) of
    the result to the mesh as read, the bound (m) it had to stay within, and the file's defects."""

    method: str
    distance_m: float
    bound_m: float
    open_edges: int
    nonmanifold_edges: int

    def to_dict(self) -> dict:
        return asdict(self)

    def describe(self) -> str:
        defects = f"{self.open_edges} open, {self.nonmanifold_edges} non-manifold edges"
        return f"repair '{self.method}' ({defects} in the file; {self.distance_m * 1e3:.3g} mm from it, " \
               f"bound {self.bound_m * 1e3:.3g} mm)"


def surface_distance(a: trimesh.Trimesh, b: trimesh.Trimesh, samples: int = SAMPLES, seed: int = 0) -> float:
    """Hausdorff-like distance (m) of two surfaces: the largest distance of ``samples`` seeded
    points on either surface (and its vertices) to the other surface."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for source, target in ((a, b), (b, a)):
        points, _ = trimesh.sample.sample_surface(source, samples, seed=int(rng.integers(2 ** 31)))
        points = np.vstack([points, source.vertices])
        _, distances, _ = trimesh.proximity.closest_point(target, points)
        worst = max(worst, float(np.max(distances)))
    return worst


def _merged_seams(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    merged = trimesh.Trimesh(mesh.vertices.copy(), mesh.faces.copy(), process=False)
    merged.merge_vertices(merge_tex=True, merge_norm=True)
    return merged


@contextlib.contextmanager
def _quiet_stderr():
    """File descriptor 2 sent to /dev/null while the block runs (what C++ code writes there too)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _meshfix(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    import pymeshfix  # noqa: PLC0415 - only a mesh the lighter steps cannot repair needs it

    pieces = []
    for part in _merged_seams(mesh).split(only_watertight=False):
        if len(part.faces) < 4:
            continue
        with _quiet_stderr():  # MeshFix prints "could not fix everything" from C++, whatever verbose says
            vertices, faces = pymeshfix.clean_from_arrays(np.ascontiguousarray(part.vertices, dtype=np.float64),
                                                           np.ascontiguousarray(part.faces, dtype=np.int32))
        if len(faces):
            fixed = trimesh.Trimesh(vertices, faces, process=True)
            trimesh.repair.fix_normals(fixed)
            pieces.append(fixed)
    if not pieces:
        raise ValueError("MeshFix left no triangles")
    if len(pieces) > 1 and all(edge_defects(p) == (0, 0) for p in pieces):
        return union(pieces)
    return trimesh.util.concatenate(pieces)


def repair_user_mesh(object_id: str, mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, Repair]:
    """The first of METHODS' results that passes `validate_mesh` (within the bound for the steps
    after ``none``), with its record; ObjectError naming each step's defect otherwise."""
    defects = edge_defects(mesh)
    bound = DISTANCE_BOUND * float(np.max(mesh.extents))
    failures = []

    def record(method: str, repaired: trimesh.Trimesh) -> Repair:
        distance = 0.0 if repaired is mesh else surface_distance(mesh, repaired)
        return Repair(method, distance, bound, *defects)

    for method, make in (("scan repair", ycb.repair), ("none", lambda m: m),
                         ("merge seams", lambda m: ycb.repair(_merged_seams(m))), ("fill holes", _meshfix)):
        try:
            repaired = make(mesh)
            validate_mesh(object_id, repaired)
        except (ObjectError, ValueError, RuntimeError) as error:
            failures.append(f"{method}: {str(error).removeprefix(f'object {object_id!r}: ')}")
            continue
        result = record(method, repaired)
        if method == "scan repair" or result.distance_m <= bound:  # the scan repair: as before this module
            return repaired, result
        failures.append(f"{method}: {result.distance_m * 1e3:.3g} mm from the file")
    raise ObjectError(f"object '{object_id}': mesh is not watertight ({defects[0]} open edges, {defects[1]} "
                      f"non-manifold edges) and no repair gives a watertight mesh within {bound * 1e3:.3g} mm "
                      f"({DISTANCE_BOUND:.0%} of its largest extent) of it: {'; '.join(failures)}")
