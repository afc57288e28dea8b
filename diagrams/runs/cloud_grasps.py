"""Grasps from a point cloud alone: a camera's partial view, or a file (``palmgrasp grasp --cloud``).

Without an object model there is no centre of mass, no SDF and no verifier, so only methods
that declare ``from_cloud`` run (palm-diffusion, diffusion-unanchored: Where2Grasp, the
diffusion sampler and the cloud-based penetration stand-in); given a hand that closes at
candidates (a benchmark's simulated one), so do those that declare ``from_cloud_with_hand``
(the ``tactile-refined-k*`` methods). They plan in the cloud frame K
(`diagrams.station.cameras.cloud_frame`: the cloud's centroid or, with its cameras' views, a
quarter of the object's assumed thickness behind each view's centroid, toward the object's
centre; the axes of the frame F the cloud is given in, which must have z up); the grasps come
back in F.

A cloud file is a PLY (points, with ``nx ny nz`` vertex normals if it has them) or an NPZ with
``points`` (N, 3), optional ``normals`` (N, 3) and optional ``viewpoint`` (3,) (the camera's
position), in metres; the viewpoint of a PLY (or of an NPZ without one) is given beside the
file (``grasp --cloud FILE --viewpoint X Y Z``). Missing normals are estimated with Drake (`PointCloud.EstimateNormals`)
and turned toward the viewpoint or, without one, away from the centroid, which is wrong on
concave surfaces seen from outside them (the inside of a bowl): give normals or a viewpoint there.
With a viewpoint the camera's view is rendered back from the cloud (`DepthView.from_cloud`), the
hand is kept out of the space it never saw and the diffusion methods plan on the cloud the learned
view completion completes (`diagrams.methods.completed_cloud`); without one that space counts as
free, and ``grasp --cloud`` says so.

A cloud is refused, in one line naming it, when it is not that of a hand-held object (largest
extent 1 cm to 0.5 m, `object_models.user_mesh.check_extent`, with the meshes' hint at
millimetres or centimetres) or its viewpoint is not three finite numbers. A cloud of more than
`MAX_POINTS` points is downsampled to that many (`learned.points.cloud_checks.downsample_index`,
seeded), and `grasp_cloud_file` says so.
"""

from __future__ import annotations

import dataclasses
import time
import zipfile
from pathlib import Path

import numpy as np
import trimesh

from diagrams.methods.interface import GraspMethod, GraspRequest, RankedGrasps
from diagrams.methods.registry import make_method, method_class, method_names
from diagrams.protocol.verifier import GraspVerifier, VerifiedGrasp
from diagrams.runs.jsonl import write_json
from diagrams.runs.own_object import grasp_record, score_line
from diagrams.runs.propose import checked_proposal
from diagrams.station.cameras import VIEW_CENTRE_OFFSET, cloud_frame, estimate_normals
from hand_models import HandSpec, moved_grasps
from learned.points.cloud_checks import (
    MAX_POINTS,
    check_cloud,
    check_viewpoint,
    downsample_index,
    downsampling_note,
    farthest_point_index,
    thin_index,
)
from learned.points.free_space import DepthView
from object_models.user_mesh import check_extent, convert_remedy

CLOUD_SUFFIXES = (".ply", ".npz")
NPY_MAGIC, ZIP_MAGIC = b"\x93NUMPY", b"PK"


def cloud_methods() -> list[str]:
    """The registered methods that propose from a cloud alone."""
    return [name for name in method_names() if getattr(method_class(name), "from_cloud", False)]


def _cloud_method(method: str | GraspMethod, hand_closes: bool = False) -> GraspMethod:
    instance = make_method(method) if isinstance(method, str) else method
    if not (instance.from_cloud or (hand_closes and instance.from_cloud_with_hand)):
        name = method if isinstance(method, str) else type(method).__name__
        raise ValueError(f"method '{name}' needs the object's model (a mesh: --mesh), not a cloud alone; from a "
                         f"cloud: {', '.join(cloud_methods())}")
    return instance


class VerifierInCloudFrame:
    """A `GraspVerifier` of the object in a frame F (the benchmark's simulated hand) asked for
    grasps in the cloud frame K (K = F shifted to ``p_FK``, the same axes): what a method that
    closes the hand at candidates planned from a cloud is given. Its ``counts`` are the verifier's."""

    def __init__(self, verifier: GraspVerifier, p_FK: np.ndarray):
        self.verifier, self.p_FK = verifier, np.asarray(p_FK, float)

    @property
    def counts(self) -> dict:
        return self.verifier.counts

    def penetration(self, q_K: np.ndarray) -> np.ndarray:
        return self.verifier.penetration(moved_grasps(q_K, self.p_FK))

    def passes(self, depths: np.ndarray) -> np.ndarray:
        return self.verifier.passes(depths)

    def settle_close(self, q_K: np.ndarray, precheck: bool = True) -> VerifiedGrasp:
        verified = self.verifier.settle_close(moved_grasps(q_K, self.p_FK), precheck)
        return dataclasses.replace(verified, q=moved_grasps(verified.q, -self.p_FK))


def in_cloud_frame(points_F: np.ndarray, views: tuple[DepthView, ...] = (),
                   view_centre_offset: float = VIEW_CENTRE_OFFSET) -> tuple[np.ndarray, np.ndarray, tuple]:
    """(p_FK, the points in K, the views in K) of a cloud in F: its cloud frame K (`cloud_frame`,
    the same axes as F)."""
    p_FK = cloud_frame(points_F, views, view_centre_offset).translation()
    return p_FK, points_F - p_FK, tuple(view.moved(p_FK) for view in views)


def grasps_from_cloud(method: str | GraspMethod, points_F, normals_F, hand: HandSpec, candidates: int, grasps: int,
                      seed: int, name: str = "cloud", max_points: int = MAX_POINTS,
                      views: tuple[DepthView, ...] = (), verifier: GraspVerifier | None = None,
                      view_centre_offset: float = VIEW_CENTRE_OFFSET) -> RankedGrasps:
    """``grasps`` ranked grasps of ``method`` (of ``candidates``) for a cloud in a z-up frame
    F, planned in the cloud frame K and returned in F; ``views`` are the depth views in F of the
    cameras that gave the cloud, where known (the method keeps the hand out of what they never
    saw; with them K lies behind the centroid, `cloud_frame`, by ``view_centre_offset``).
    ``verifier``, a simulated hand closing on the object in F, lets the methods that close
    the hand at their candidates run (``from_cloud_with_hand``: the ``tactile-refined-k*``
    methods; `VerifierInCloudFrame`), as ``palmgrasp pick`` runs them with a real hand. Bad
    input (also a cloud that is not hand-sized in metres) is a ValueError naming ``name``. A
    cloud of more than ``max_points`` is downsampled to that many first (seeded by ``seed``;
    `read_cloud_file` does it and says so)."""
    instance = _cloud_method(method, hand_closes=verifier is not None)
    points_F, normals_F = check_cloud(points_F, normals_F, name)
    if normals_F is None:
        raise ValueError(f"{name}: no normals (estimate them: `read_cloud_file` does)")
    check_cloud_extent(points_F, name, convert_remedy("the points"))
    keep = downsample_index(points_F, max_points, np.random.default_rng([seed, 1]))
    points_F, normals_F = points_F[keep], normals_F[keep]
    p_FK, points_K, views_K = in_cloud_frame(points_F, views, view_centre_offset)
    hand_K = None if verifier is None else VerifierInCloudFrame(verifier, p_FK)
    request = GraspRequest(points_K, normals_F, hand, candidates, grasps, np.random.default_rng(seed),
                           verifier=hand_K, views=views_K)
    ranked = checked_proposal(instance, request)
    return RankedGrasps(moved_grasps(ranked.q, p_FK), ranked.scores, ranked.details)


def check_cloud_extent(points: np.ndarray, name: str, remedy) -> None:
    """ObjectError (a ValueError) naming ``name`` unless the cloud's largest extent is that of a
    hand-held object, with the meshes' units hint (`object_models.user_mesh.check_extent`)."""
    check_extent(name, float(np.max(np.ptp(points, axis=0))), remedy)


@dataclasses.dataclass(frozen=True)
class CloudFile:
    """A cloud file as read: points and normals (N, 3) in the file's frame, how many points the
    file holds, when it held more than were kept how they were downsampled, the camera's
    position (3,) where the file gives it, and then its view of the cloud rendered back from the
    points (`DepthView.from_cloud`; none without a viewpoint: unseen space counts as free)."""

    points: np.ndarray
    normals: np.ndarray
    file_points: int
    downsampled: str | None = None
    viewpoint: np.ndarray | None = None
    views: tuple[DepthView, ...] = ()


def read_cloud_file(path: Path, max_points: int = MAX_POINTS, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(points, normals) (N, 3) of a PLY or NPZ cloud file (see `load_cloud_file`)."""
    cloud = load_cloud_file(path, max_points, seed)
    return cloud.points, cloud.normals


def load_cloud_file(path: Path, max_points: int = MAX_POINTS, seed: int = 0, viewpoint=None) -> CloudFile:
    """A PLY or NPZ cloud file, checked (see the module doc), at most ``max_points`` of it (more
    are downsampled, seeded by ``seed``), normals estimated where it has none; ``viewpoint``
    (3,) is the camera's position for a file that gives none (a ValueError where the file
    gives one too)."""
    path = Path(path)
    name = f"cloud file '{path}'"
    if not path.is_file():
        raise ValueError(f"{name}: no such file")
    if path.suffix.lower() not in CLOUD_SUFFIXES:
        raise ValueError(f"{name}: expected one of {CLOUD_SUFFIXES}, got '{path.suffix}'")
    if path.suffix.lower() == ".npz" and (problem := _not_npz(path)):
        raise ValueError(f"{name}: {problem}")
    try:
        if path.suffix.lower() == ".npz":
            points, normals, file_viewpoint = _read_npz(path)
        else:
            (points, normals), file_viewpoint = _read_ply(path), None
    except (OSError, ValueError, KeyError, IndexError, TypeError, zipfile.BadZipFile) as error:
        raise ValueError(f"{name}: unreadable ({error})") from None
    if file_viewpoint is not None and viewpoint is not None:
        raise ValueError(f"{name}: the file gives a viewpoint {np.asarray(file_viewpoint).tolist()} and so does "
                         f"--viewpoint; give one")
    viewpoint = file_viewpoint if viewpoint is None else viewpoint
    points, normals = check_cloud(points, normals, name)
    viewpoint = None if viewpoint is None else check_viewpoint(viewpoint, name)
    check_cloud_extent(points, name, convert_remedy("the file", "; grasp --cloud reads metres, --scale is for meshes"))
    file_points, downsampled = len(points), None
    if file_points > max_points:  # thinned before normals are estimated (dense enough for them), sampled after
        subset = thin_index(file_points, max_points, np.random.default_rng(seed))
        points, normals = points[subset], None if normals is None else normals[subset]
    if normals is None:
        normals = estimate_normals(points, viewpoint)
    if file_points > max_points:
        keep = farthest_point_index(points, max_points)
        points, normals = points[keep], normals[keep]
        downsampled = downsampling_note(file_points, max_points, seed)
    points, normals = check_cloud(points, normals, f"{name} (estimated normals)")
    try:
        views = () if viewpoint is None else (DepthView.from_cloud(points, viewpoint),)
    except ValueError as error:
        raise ValueError(f"{name}: {error}") from None
    return CloudFile(points, normals, file_points, downsampled, viewpoint, views)


def _not_npz(path: Path) -> str | None:
    """Why the file is not an NPZ archive, from its first bytes (None: it looks like one)."""
    with path.open("rb") as file:
        magic = file.read(len(NPY_MAGIC))
    if magic.startswith(ZIP_MAGIC):
        return None
    held = "a single .npy array, as numpy.save writes" if magic == NPY_MAGIC else "no zip archive"
    return f"not an NPZ archive ({held}); write one with numpy.savez(file, points=..., [normals=...], [viewpoint=...])"


def _read_npz(path: Path) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    with np.load(path, allow_pickle=False) as data:
        if "points" not in data:
            raise ValueError(f"holds {sorted(data.files)}, no 'points'")
        points = np.asarray(data["points"], float)
        normals = np.asarray(data["normals"], float) if "normals" in data else None
        viewpoint = np.asarray(data["viewpoint"], float) if "viewpoint" in data else None
    return points, normals, viewpoint


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    loaded = trimesh.load(path, process=False)
    points = np.asarray(getattr(loaded, "vertices", []), float)
    vertex = loaded.metadata.get("_ply_raw", {}).get("vertex", {}).get("data")
    names = () if vertex is None else (vertex.dtype.names if hasattr(vertex, "dtype") else tuple(vertex))
    if all(k in names for k in ("nx", "ny", "nz")):  # binary PLY: a structured array, ASCII: a dict
        return points, np.column_stack([vertex["nx"], vertex["ny"], vertex["nz"]]).astype(float)
    return points, None


def grasp_cloud_file(path: Path, method: str, grasps: int = 8, candidates: int = 64, seed: int = 0,
                     out: Path = Path("grasp_out"), viewpoint=None) -> list[dict]:
    """``palmgrasp grasp --cloud FILE [--viewpoint X Y Z]``: ``method``'s grasps for the cloud in
    ``path`` (seen from ``viewpoint`` in F, where the file gives none), written to
    ``out/grasps.json`` in the file's frame F (X_FH; no simulation: there is no object model to
    simulate); returns the grasp records."""
    start = time.perf_counter()
    if grasps <= 0 or candidates < grasps:
        raise ValueError(f"need --grasps > 0 and --candidates >= --grasps; got {grasps}, {candidates}")
    cloud = load_cloud_file(path, seed=seed, viewpoint=viewpoint)
    points, normals = cloud.points, cloud.normals
    if cloud.downsampled:
        print(f"cloud file '{path}': {cloud.downsampled}")
    hand = HandSpec.load()
    if cloud.viewpoint is None:
        print(f"cloud file '{path}': no viewpoint, so the space behind the cloud counts as free (give the camera's "
              f"position with --viewpoint X Y Z, or as 'viewpoint' in an NPZ, to keep the hand out of what it never "
              f"saw)")
    ranked = grasps_from_cloud(method, points, normals, hand, candidates, grasps, seed, f"cloud file '{path}'",
                               views=cloud.views)
    records = [grasp_record(index, q, score, hand, frame="F") for index, (q, score) in
               enumerate(zip(ranked.q, ranked.scores))]
    for index, score in enumerate(ranked.scores):
        print(score_line(index, score))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "grasps.json", {"cloud": str(path), "points": len(points), "file_points": cloud.file_points,
                                     "viewpoint": None if cloud.viewpoint is None else cloud.viewpoint.tolist(),
                                     "downsampled": cloud.downsampled, "method": method, "seed": seed,
                                     "candidates": candidates, "frame": "F, the cloud file's frame",
                                     "p_FK": cloud_frame(points, cloud.views).translation().tolist(),
                                     "simulated": False,
                                     "grasps": records})
    print(f"{path}, {method}: {len(records)} grasps from {len(points)} points in {out / 'grasps.json'} "
          f"({time.perf_counter() - start:.1f} s)")
    return records
