"""pybullet's random_urdfs: 1,000 blobs `random_urdfs/NNN/NNN.obj`, each split into convex `o` groups.

trimesh merges an OBJ's groups, so the OBJ is parsed here: each `o` group's faces name the
vertices of one convex piece (faces may be `v`, `v/vt`, `v//vn` or `v/vt/vn`, indices global
or negative). Pieces are the groups' convex hulls, each grown by DILATION (0.5 mm) so that
pieces which merely touch along a cut plane fuse; the mesh is their exact union.

Scale: the URDF's collision mesh scale (0.015 for all), then one uniform factor that brings
the blob to hand size: f = min(1, MAX_EXTENT / e_max, MAX_MIN_EXTENT / e_min), raised to
MIN_EXTENT / e_max if that is larger (e: the scaled AABB extents). A blob whose smallest
extent is still under MIN_THICKNESS is skipped as too thin.

Categories: k-means (scipy kmeans2, k-means++ init, fixed seed) on standardised scale-free
descriptors: the sorted extents over the largest (2), log of the number of pieces, the sum of
piece hull volumes over the hull volume of all (convexity), and the hull volume over the AABB
volume (boxiness). Clusters are named `random_urdfs/cluster_XX`, numbered by cluster size
(largest first).
"""

import hashlib
import json
import logging
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet_data
from scipy.cluster.vq import kmeans2
from scipy.spatial import ConvexHull, QhullError

from object_models.errors import ObjectError
from object_models.geometry import dilated_hull, union
from object_models.processing import RawObject

SOURCE = "random_urdfs"
MAX_EXTENT = 0.20  # m
MIN_EXTENT = 0.04  # m, for the largest extent
MAX_MIN_EXTENT = 0.09  # m, for the smallest extent (a hand must span it)
MIN_THICKNESS = 0.003  # m
DILATION = 5e-4  # m, growth of each piece so that touching pieces fuse in the union
NUM_CLUSTERS = 16
CLUSTER_SEED = 0

log = logging.getLogger(__name__)


def data_dir() -> Path:
    return Path(pybullet_data.getDataPath()) / "random_urdfs"


def names() -> list[str]:
    return sorted(p.name for p in data_dir().iterdir() if (p / f"{p.name}.obj").is_file())


def _paths(name: str) -> tuple[Path, Path]:
    folder = data_dir() / name
    obj, urdf = folder / f"{name}.obj", folder / f"{name}.urdf"
    if not obj.is_file():
        raise ObjectError(f"object '{SOURCE}/{name}': no file {obj}")
    return obj, urdf


def read_groups(obj_path: Path) -> list[np.ndarray]:
    """The vertices (N_i,3) used by the faces of each `o` group of an OBJ file, in file order."""
    vertices, groups = [], []
    for line in obj_path.read_text().splitlines():
        if line.startswith("v "):
            vertices.append(line.split()[1:4])
        elif line.startswith("o ") or (line.startswith("f ") and not groups):
            groups.append([])
        if line.startswith("f "):
            count = len(vertices)
            for token in line.split()[1:]:
                index = int(token.split("/", 1)[0])
                groups[-1].append(index - 1 if index > 0 else count + index)
    v = np.array(vertices, dtype=float).reshape(-1, 3)
    return [v[np.unique(g)] for g in groups if g]


def urdf_scale(urdf_path: Path) -> np.ndarray:
    """The collision mesh's `scale` attribute (3,), or ones when the URDF gives none."""
    if not urdf_path.is_file():
        return np.ones(3)
    mesh = ET.parse(urdf_path).getroot().find(".//collision/geometry/mesh")
    if mesh is None or "scale" not in mesh.attrib:
        return np.ones(3)
    return np.array([float(s) for s in mesh.attrib["scale"].split()])


def hand_size_factor(extents: np.ndarray) -> float:
    """The uniform factor of the module docstring's rule for AABB extents (3,)."""
    e_min, e_max = float(np.min(extents)), float(np.max(extents))
    factor = min(1.0, MAX_EXTENT / e_max, MAX_MIN_EXTENT / e_min)
    return max(factor, MIN_EXTENT / e_max)


def load_pieces(name: str) -> tuple[list[np.ndarray], dict]:
    """The scaled vertices of each convex group, and the scale notes; ObjectError if unusable."""
    obj, urdf = _paths(name)
    groups = read_groups(obj)
    object_id = f"{SOURCE}/{name}"
    if not groups:
        raise ObjectError(f"object '{object_id}': {obj.name} has no faces")
    all_v = np.vstack(groups)
    if not np.all(np.isfinite(all_v)):
        bad = int(np.sum(~np.isfinite(all_v).all(axis=1)))
        raise ObjectError(f"object '{object_id}': {obj.name} has {bad} NaN or infinite vertices")
    scale = urdf_scale(urdf)
    extents = np.ptp(all_v, axis=0) * scale
    factor = hand_size_factor(extents)
    if factor * extents.min() < MIN_THICKNESS:
        raise ObjectError(
            f"object '{object_id}': too thin ({1e3 * factor * extents.min():.2f} mm at hand size)"
        )
    notes = {"urdf_scale": scale.tolist(), "hand_size_factor": factor, "num_groups": len(groups)}
    return [g * scale * factor for g in groups], notes


def source_hash(name: str) -> str:
    digest = hashlib.sha256()
    for path in _paths(name):
        if path.is_file():
            digest.update(path.read_bytes())
    rule = [MAX_EXTENT, MIN_EXTENT, MAX_MIN_EXTENT, MIN_THICKNESS, DILATION]
    digest.update(json.dumps(rule).encode())
    return digest.hexdigest()


def build(name: str) -> RawObject:
    groups, notes = load_pieces(name)
    pieces = [h for h in (dilated_hull(g, DILATION) for g in groups if len(g) >= 4) if h.volume > 0]
    if not pieces:
        raise ObjectError(f"object '{SOURCE}/{name}': every convex group is degenerate")
    notes["num_degenerate_groups"] = len(groups) - len(pieces)
    return RawObject(union(pieces), pieces, notes)


def _hull_volume(points: np.ndarray) -> float:
    try:
        return float(ConvexHull(points).volume)
    except (QhullError, ValueError):
        return 0.0  # a flat or too small group


def descriptor(groups: list[np.ndarray]) -> np.ndarray:
    """The scale-free shape descriptor (5,) of the module docstring."""
    all_v = np.vstack(groups)
    extents = np.sort(np.ptp(all_v, axis=0))
    hull = _hull_volume(all_v)
    pieces = sum(_hull_volume(g) for g in groups)
    return np.array(
        [
            extents[0] / extents[2],
            extents[1] / extents[2],
            np.log(len(groups)),
            pieces / hull,
            hull / np.prod(extents),
        ]
    )


def scan() -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Descriptors of every usable blob, and the reason each unusable one is skipped."""
    descriptors, skipped = {}, {}
    for name in names():
        try:
            groups, _ = load_pieces(name)
        except ObjectError as e:
            skipped[name] = str(e)
            log.warning("skipping %s", e)
            continue
        descriptors[name] = descriptor(groups)
    return descriptors, skipped


def cluster(descriptors: dict[str, np.ndarray]) -> dict[str, str]:
    """The category `random_urdfs/cluster_XX` of each blob (see the module docstring)."""
    names_ = sorted(descriptors)
    x = np.array([descriptors[n] for n in names_])
    x = (x - x.mean(axis=0)) / x.std(axis=0)
    _, labels = kmeans2(x, NUM_CLUSTERS, minit="++", seed=np.random.default_rng(CLUSTER_SEED))
    by_size = np.argsort(-np.bincount(labels, minlength=NUM_CLUSTERS), kind="stable")
    rank = np.empty(NUM_CLUSTERS, dtype=int)
    rank[by_size] = np.arange(NUM_CLUSTERS)
    return {n: f"{SOURCE}/cluster_{rank[label]:02d}" for n, label in zip(names_, labels)}
