"""A user's own mesh file (STL, OBJ or PLY) as an `ObjectAsset`, processed as library objects are.

The mesh is scaled (metres = file units * scale), repaired by `repair.repair_user_mesh` (the YCB
scans' repair first, then merged texture seams or MeshFix's hole filling where that leaves it
not watertight, within 1% of the largest extent of the file), checked with
`processing.validate_mesh`, cut into convex pieces by the same coacd settings, and written
by `processing.process` into the asset cache. The entry is keyed by the file's sha256 and the
scale (`user/<name>-<digest>`), so a second call with the same file and scale only reads it.
Processing takes seconds to about half a minute (mostly the convex decomposition); while it
runs, a progress bar on stderr names each of its stages and a line says the repair used
(`load_user_mesh(progress=False)`: neither). The repair used and its distance to the file are
the asset's ``provenance["repair"]`` (`repair.Repair`).
The asset has id `user/<name>`, source, category and split `user`: never 'seen' or 'unseen'.

A file with NaN or infinite vertex coordinates is refused (not repaired by dropping the
triangles that use them). `check_extent` is the one size check of a user's object, meshes and
clouds alike (`diagrams.runs.cloud_grasps`): an object outside 1 cm to 0.5 m is refused, and where
millimetres or centimetres would make it hand-sized the message says so and what to do where
it is read (a `Remedy`: `--scale` for `grasp --mesh`, converting the file where no flag scales it).
"""

import contextlib
import hashlib
import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh
from tqdm import tqdm

from object_models import processing, repair, ycb
from object_models.asset import ObjectAsset
from object_models.cache import AssetCache, default_cache_root
from object_models.errors import ObjectError

SOURCE = "user"
SPLIT = "user"  # not a split of the library: user objects never touch training or tuning
SUFFIXES = (".stl", ".obj", ".ply")
MIN_EXTENT, MAX_EXTENT = 0.01, 0.5  # m: the largest extent of a hand-held object
TYPICAL_EXTENT = 0.1  # m: of the units that give a plausible extent, the hint names the one nearest this
UNITS = ((1e-3, "millimetres"), (1e-2, "centimetres"))
Remedy = Callable[[float, str, float], str]  # (metres per file unit, its name, the extent so) -> what to do
BAR_FORMAT = "{l_bar}{bar}| {n_fmt}/{total_fmt} stages [{elapsed}{postfix}]"  # the stage named in the postfix


def mesh_digest(path: Path, scale: float) -> str:
    """sha256 of the file's bytes, the scale and the processing parameters (the repair's version
    among them, so that an entry made before the repair was recorded is made again)."""
    digest = hashlib.sha256(Path(path).read_bytes())
    params = {"scale": scale, "coacd": ycb.COACD_PARAMS, "repair": repair.REPAIR_VERSION,
              "repair_bound": repair.DISTANCE_BOUND}
    digest.update(json.dumps(params, sort_keys=True).encode())
    return digest.hexdigest()


def read_mesh(path: Path, scale: float = 1.0, remedy: Remedy | None = None) -> trimesh.Trimesh:
    """The file's triangles in metres; ObjectError naming the file for an unreadable or empty
    mesh, NaN or infinite vertices, or an implausible size (with ``remedy``'s hint at the units
    that look right; default: the `grasp --mesh` flag, `scale_remedy`)."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise ObjectError(f"mesh file '{path}': suffix '{path.suffix}' is not one of {', '.join(SUFFIXES)}")
    if not scale > 0 or not np.isfinite(scale):
        raise ObjectError(f"mesh file '{path}': --scale {scale:g} must be a positive number")
    try:  # unprocessed, so that NaN vertices are seen here (processing drops their triangles silently)
        mesh = trimesh.load_mesh(path, file_type=path.suffix[1:].lower(), process=False)
    except FileNotFoundError:
        raise ObjectError(f"mesh file '{path}': no such file") from None
    except Exception as error:  # noqa: BLE001 - trimesh's loaders raise many kinds on a malformed file
        raise ObjectError(f"mesh file '{path}': not a readable mesh ({type(error).__name__}: {error})") from None
    if isinstance(mesh, trimesh.Scene):
        mesh = mesh.to_mesh()
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ObjectError(f"mesh file '{path}': holds no triangles")
    check_finite_vertices(path, mesh)
    mesh.process()  # what loading with trimesh's default does: merge duplicate vertices
    mesh.apply_scale(scale)
    note = f" at --scale {scale:g}" if remedy is None else f" at scale {scale:g}" if scale != 1.0 else ""
    check_extent(f"mesh file '{path}'", float(np.max(mesh.extents)), remedy or scale_remedy(scale), note)
    return mesh


def check_finite_vertices(path: Path, mesh: trimesh.Trimesh) -> None:
    """ObjectError naming the file and the count unless every vertex coordinate is finite."""
    bad = ~np.all(np.isfinite(mesh.vertices), axis=1)
    if np.any(bad):
        faces = int(np.sum(np.any(bad[mesh.faces], axis=1)))
        raise ObjectError(f"mesh file '{path}': {int(bad.sum())} of {len(bad)} vertices have NaN or infinite "
                          f"coordinates ({faces} of {len(mesh.faces)} triangles use them); fix or re-export the file")


def check_extent(name: str, extent: float, remedy: Remedy, note: str = "") -> None:
    """ObjectError ``"{name}: largest extent ... m{note} is not that of a hand-held object (0.01
    to 0.5 m)"`` unless ``extent`` (m) is in that range. Where the values read as millimetres or
    centimetres give a hand-sized extent (the one nearest 0.1 m if both do), the message ends
    with ``remedy(metres per unit, unit, the extent in metres that gives)``."""
    if MIN_EXTENT <= extent <= MAX_EXTENT:
        return
    problem = f"{name}: largest extent {extent:.4g} m{note} is not that of a hand-held object " \
              f"({MIN_EXTENT:g} to {MAX_EXTENT:g} m)"
    plausible = [(abs(np.log(extent * factor / TYPICAL_EXTENT)), factor, unit) for factor, unit in UNITS
                 if MIN_EXTENT <= extent * factor <= MAX_EXTENT]
    if plausible:
        _, factor, unit = min(plausible)
        raise ObjectError(f"{problem}; {remedy(factor, unit, extent * factor)}")
    raise ObjectError(problem)


def scale_remedy(scale: float) -> Remedy:
    """The hint where ``--scale`` sets the units (`palmgrasp grasp --mesh`), the file read at ``scale``."""
    def remedy(factor: float, unit: str, metres: float) -> str:
        flag = f"looks like {unit}, pass --scale {factor:g}" if scale == 1.0 else f"try --scale {scale * factor:g}"
        return f"{flag} ({metres:.3g} m)"
    return remedy


def convert_remedy(what: str = "the file", then: str = "") -> Remedy:
    """The hint where no flag scales the values (a cloud, a file of `--objects-dir`): convert
    ``what`` to metres; ``then`` (formatted with ``{factor}``) follows, if given."""
    def remedy(factor: float, unit: str, metres: float) -> str:
        hint = f"looks like {unit}: convert {what} to metres (coordinates x {factor:g}: {metres:.3g} m)"
        return hint + then.replace("{factor}", f"{factor:g}")
    return remedy


def user_object_id(path: Path) -> str:
    """`user/<file stem>`."""
    return f"{SOURCE}/{Path(path).stem}"


def load_user_mesh(path: Path, scale: float = 1.0, object_id: str | None = None, category: str = SOURCE,
                   cache: AssetCache | None = None, progress: bool = True,
                   remedy: Remedy | None = None) -> ObjectAsset:
    """The processed asset of a mesh file (id `object_id`, default `user/<stem>`), from the cache
    when the same file and scale were processed before; ObjectError naming the file otherwise.
    ``progress``: a bar over the processing stages while the file is processed (not when cached);
    ``remedy``: the units hint of a mis-sized file (`read_mesh`)."""
    path = Path(path)
    object_id = object_id or user_object_id(path)
    cache = cache or AssetCache(default_cache_root())
    if not path.is_file():
        raise ObjectError(f"mesh file '{path}': no such file")
    digest = mesh_digest(path, scale)
    key = f"{object_id}-{digest[:16]}"

    def build(folder: Path) -> None:
        mesh = read_mesh(path, scale, remedy)
        try:  # a bad file fails here, before any bar is shown
            mesh, repaired = repair.repair_user_mesh(object_id, mesh)
            if progress:
                print(f"'{path.name}': {repaired.describe()}", file=sys.stderr)
            with tqdm(total=2, desc=f"processing '{path.name}'", bar_format=BAR_FORMAT, disable=not progress) as bar:
                with _stage(bar, "convex pieces"):
                    pieces = ycb.decompose(mesh, preprocess=False)
                with _stage(bar, "SDF grid, point cloud, files"):
                    raw = processing.RawObject(mesh, pieces, {"file": str(path), "sha256": digest, "scale": scale,
                                                                "repair": repaired.to_dict()})
                    processing.process(object_id, raw, folder)
        except (ObjectError, RuntimeError, ValueError) as error:
            raise ObjectError(f"mesh file '{path}': {error}") from error

    entry = cache.get_or_build(key, digest, build)
    return ObjectAsset.read(entry, object_id, category, SPLIT)


@contextlib.contextmanager
def _stage(bar: tqdm, name: str):
    """Shows ``name`` on ``bar`` while the stage runs and counts it when it is done."""
    bar.set_postfix_str(name)
    yield
    bar.update()


class UserMeshes:
    """The mesh files under one folder (recursively) as objects `user/<relative path without
    suffix>`, category the file's folder name (its stem at the top level), files in metres (no
    flag scales them: a file in other units is refused with a hint to convert it).
    `files` maps each relative path to its sha256, so a run can record and recheck them."""

    def __init__(self, directory: Path):
        self.directory = Path(directory).resolve()
        if not self.directory.is_dir():
            raise ObjectError(f"--objects-dir '{directory}': not a directory")
        paths = sorted(p for p in self.directory.rglob("*") if p.is_file() and p.suffix.lower() in SUFFIXES)
        if not paths:
            raise ObjectError(f"--objects-dir '{directory}': no {', '.join(SUFFIXES)} file in it")
        self._paths: dict[str, Path] = {}
        for path in paths:
            relative = path.relative_to(self.directory)
            object_id = f"{SOURCE}/{relative.with_suffix('').as_posix()}"
            if object_id in self._paths:
                raise ObjectError(f"--objects-dir '{directory}': '{self._paths[object_id].relative_to(self.directory)}'"
                                  f" and '{relative}' are both object '{object_id}'")
            self._paths[object_id] = path
        self.files = {p.relative_to(self.directory).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
                      for p in self._paths.values()}

    def ids(self) -> list[str]:
        return sorted(self._paths)

    def category(self, object_id: str) -> str:
        path = self._paths[object_id]
        return path.stem if path.parent == self.directory else path.parent.name

    def load(self, object_id: str) -> ObjectAsset:
        """The processed asset of one of the folder's objects (cached as `load_user_mesh` does)."""
        if object_id not in self._paths:
            raise ObjectError(f"object '{object_id}': not a mesh file of --objects-dir '{self.directory}'")
        path = self._paths[object_id]
        remedy = convert_remedy("the file", f"; --objects-dir reads metres, or grasp the file alone with palmgrasp "
                                            f"grasp --mesh '{path}' --scale {{factor}}")
        return load_user_mesh(path, object_id=object_id, category=self.category(object_id), progress=False,
                              remedy=remedy)
