"""``palmgrasp dataset views``: what a camera above a table sees of each training-pool object,
rendered once and cached, for training the diffusion models on the clouds a camera gives
(`learned.training.diffusion`, ``view_corpus``).

Each object is seen from ``views`` directions of `diagrams.station.cameras.tabletop_directions`
(seeded per object), one at a time, by the camera of ``camera_station.yaml`` at
`diagrams.station.cameras.VIEW_DISTANCE`, as `benchmarks/partial_view_sr.py` sees the evaluation
objects; each view's cloud, normals, camera position, centroid and shadow depth are written as
one shard per object (`learned.datasets.view_shards`). A view that sees too little of the
object is left out; an object with no usable view is recorded in ``errors.jsonl`` with its
reason, and the others go on.

Files in the output directory: ``views.json`` (the settings; a resumed cache must match
them, and a directory of another kind of run is refused), ``views/<object>.h5`` written
atomically as each object is done, ``errors.jsonl``. Resuming skips the objects whose shard
exists, after checking it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np

from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.manifest import claim_manifest
from diagrams.runs.object_tasks import ObjectResult, ObjectTask, run_object_tasks
from diagrams.runs.objects import object_rng, worker_context
from diagrams.station.cameras import (
    CAMERA_STATION,
    CLOUD_POINTS,
    VIEW_CROP_RADIUS,
    VIEW_DISTANCE,
    capture_views,
    tabletop_directions,
)
from diagrams.station.config import load_station_config
from diagrams.station.station import MakeGraspStation
from learned.datasets.grasp_shards import shard_name
from learned.datasets.view_shards import VIEW_DIR, ViewShard, read_view_shard, view_shard_paths, write_view_shard
from learned.threads import torch_threads

VIEW_STREAM = 2  # the view directions' draws: a stream of the object's seed apart from the generator's


@dataclasses.dataclass(frozen=True)
class ViewCacheSettings:
    """Everything that determines a cache's views: the objects, the views per object, the seed
    of their directions, and the camera's distance, crop radius and points per view."""

    object_ids: tuple[str, ...]
    views: int = 4
    seed: int = 0
    distance: float = VIEW_DISTANCE
    crop_radius: float = VIEW_CROP_RADIUS
    num_points: int = CLOUD_POINTS

    def __post_init__(self):
        if not self.object_ids:
            raise ValueError("view cache: no objects")
        if self.views < 1:
            raise ValueError(f"--views {self.views}: must be at least 1")
        object.__setattr__(self, "object_ids", tuple(self.object_ids))

    def build_id(self) -> str:
        text = json.dumps(dataclasses.asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def view_directions(settings: ViewCacheSettings, object_id: str) -> np.ndarray:
    """The object's ``views`` directions (V, 3) in O, the same on every run and resume."""
    rng = np.random.default_rng([VIEW_STREAM, int(object_rng(settings.seed, object_id).integers(2**32))])
    return tabletop_directions(rng, settings.views)


def render_object_views(task: ObjectTask) -> ObjectResult:
    """One object's `ViewShard`, in a worker (see the module doc)."""
    settings: ViewCacheSettings = task.payload
    try:
        library, hand = worker_context()
        asset = library.load(task.object_id)
        camera_config = load_station_config(CAMERA_STATION)
        station = MakeGraspStation(camera_config, hand, asset, tactile=False)
        context = station.CreateDefaultContext()
        kept, skipped = [], []
        with torch_threads(1):
            for direction in view_directions(settings, task.object_id):
                try:
                    kept.append((direction, capture_views(station, context, camera_config.cameras, direction[None],
                                                          settings.distance, settings.crop_radius,
                                                          settings.num_points)))
                except ValueError as error:  # this view saw too little
                    skipped.append(str(error))
        if not kept:
            raise ValueError(f"no view saw enough of the object: {skipped[0]}")
    except Exception as error:  # one bad object is recorded and the cache goes on
        return ObjectResult(task.object_id, error=f"{type(error).__name__}: {error}", units=settings.views)
    views = [cloud.views[0] for _, cloud in kept]
    arrays = {"points_O": np.stack([c.points_O for _, c in kept]),
              "normals_O": np.stack([c.normals_O for _, c in kept]),
              "p_OC": np.stack([np.asarray(v.X_FC)[:3, 3] for v in views]), "p_OS": np.stack([v.p_FS for v in views]),
              "shadow_depth": np.array([v.shadow_depth for v in views]),
              "directions_O": np.stack([d for d, _ in kept]), "raw_points": np.array([c.raw_points for _, c in kept])}
    shard = ViewShard({"object_id": task.object_id, "build_id": settings.build_id()}, arrays)
    return ObjectResult(task.object_id, shard, units=settings.views)


def _finished(settings: ViewCacheSettings, out: Path) -> dict[str, int]:
    """The views of each object the cache in ``out`` holds, its shards checked to be this cache's."""
    done = {}
    for path in view_shard_paths(out):
        shard = read_view_shard(path)
        if shard.attrs["build_id"] != settings.build_id():
            raise ValueError(f"view shard '{path}' belongs to another cache (build_id {shard.attrs['build_id']}, "
                             f"this cache {settings.build_id()})")
        done[shard.attrs["object_id"]] = shard.num_views
    return done


def build_view_cache(settings: ViewCacheSettings, out: Path, workers: int | None = None,
                     progress: bool = True) -> dict:
    """Builds (or resumes) the cache in ``out``; returns its counts: objects with views, views,
    object errors."""
    out = Path(out)
    manifest = {"kind": "view cache", **dataclasses.asdict(settings)}
    manifest["object_ids"] = list(settings.object_ids)
    with claim_manifest(out / "views.json", manifest, "another view cache"):
        done = _finished(settings, out)
        errors_path = out / "errors.jsonl"
        failed = {e["object_id"] for e in read_jsonl(errors_path)}
        tasks = [ObjectTask(oid, settings) for oid in settings.object_ids if oid not in done.keys() | failed]

        def write(result: ObjectResult) -> None:
            if result.error is None:
                write_view_shard(out / VIEW_DIR / shard_name(result.object_id), result.value)
                done[result.object_id] = result.value.num_views

        run_object_tasks(render_object_views, tasks, write, workers=workers,
                         total=len(settings.object_ids) * settings.views,
                         done=len(done.keys() | failed) * settings.views,
                         unit="view", desc="views", errors_path=errors_path, progress=progress)
    return {"objects": len(done), "views": sum(done.values()), "object_errors": len(read_jsonl(errors_path))}
