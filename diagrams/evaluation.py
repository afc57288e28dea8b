"""``palmgrasp eval``: grasps of one method on a split, executed under protocol v1 in worker
processes, written as per-grasp JSONL and a summary; an interrupted run resumes.

Files in the output directory:
- ``run.json``: the run's settings; a resumed run must match them.
- ``grasps.jsonl``: one record per executed grasp (object id, category, grasp index, q,
  success, reason, displacement, penetration, closing time, disturbance, timings).
- ``errors.jsonl``: one record per object that could not be evaluated, with its reason.
- ``summary.json``: the metrics of ``diagrams.metrics.summarize`` plus the protocol version.
- with ``store_tactile``: ``tactile/<object>/grasp_<k>.npz`` per simulated grasp, the settled
  tactile signature (pressure (T,), n_O (T, 3), contact_wrenches (16, 6)) and, with
  ``tactile_period``, its time series up to the end of closing (``series_*`` arrays).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import zlib
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from diagrams.config import load_station_config
from diagrams.methods import GraspRequest, RankedGrasps, make_method, method_names
from diagrams.jsonl import append_jsonl, read_jsonl
from diagrams.metrics import summarize
from diagrams.outcome import INVALID, GraspOutcome
from diagrams.parallel import run_tasks
from diagrams.rollout import RolloutResult, RolloutRunner
from hand_models import HandSpec
from object_models import ObjectAsset, ObjectLibrary


@dataclasses.dataclass(frozen=True)
class EvalSettings:
    """Everything that determines a run's records; a resumed run must have the same."""

    method: str
    split: str
    objects: int
    grasps: int
    candidates: int
    seed: int = 0
    disturbance: bool = True
    config: str | None = None
    time_step: float | None = None
    store_tactile: bool = False
    tactile_period: float | None = None
    object_ids: tuple[str, ...] | None = None

    def __post_init__(self):
        check_method_and_split(self.method, self.split, "--method")
        if self.tactile_period is not None and not (self.store_tactile and self.tactile_period > 0):
            raise ValueError(f"--tactile-period {self.tactile_period}: needs --store-tactile and a positive period")
        if self.objects <= 0 or self.grasps <= 0 or self.candidates < self.grasps:
            raise ValueError(f"need --objects > 0, --grasps > 0 and --candidates >= --grasps; got "
                             f"{self.objects}, {self.grasps}, {self.candidates}")


def check_method_and_split(method: str, split: str, flag: str) -> None:
    """ValueError unless ``method`` is a registered method (given as ``flag``) and ``split``
    is 'seen' or 'unseen'."""
    if method not in method_names():
        raise ValueError(f"{flag} '{method}': unknown (known: {', '.join(method_names())})")
    if split not in ("seen", "unseen"):
        raise ValueError(f"--split '{split}': must be 'seen' or 'unseen'")


def claim_manifest(manifest: Path, wanted: dict, what: str) -> None:
    """Writes ``wanted`` to ``manifest`` (a JSON file of a run's settings), or checks that the
    one there is the same; another run's is a ValueError naming the differing settings, and
    nothing in the directory is touched."""
    if not manifest.exists():
        manifest.write_text(json.dumps(wanted, indent=2))
        return
    found = json.loads(manifest.read_text())
    if found != wanted:
        differing = sorted(k for k in wanted if found.get(k) != wanted[k])
        raise ValueError(f"output directory '{manifest.parent}' holds {what} (differs in: "
                         f"{', '.join(differing)}); choose another --out")


def select_objects(library: ObjectLibrary, split: str, count: int, seed: int) -> list[str]:
    """``count`` ids of ``split``, a seeded shuffle of the sorted ids (stable across runs)."""
    ids = library.ids(split=split)
    if count > len(ids):
        raise ValueError(f"--objects {count}: the '{split}' split has only {len(ids)} objects")
    order = np.random.default_rng(seed).permutation(len(ids))[:count]
    return [ids[i] for i in order]


def object_seed(seed: int, object_id: str) -> list[int]:
    """The seed sequence of one object's candidates: the run's seed and a hash of the id."""
    return [seed, zlib.crc32(object_id.encode())]


def object_rng(seed: int, object_id: str) -> np.random.Generator:
    """The generator of one object's candidates: the same on every run and every resume."""
    return np.random.default_rng(object_seed(seed, object_id))


@dataclasses.dataclass(frozen=True)
class _ObjectTask:
    object_id: str
    settings: EvalSettings
    skip: frozenset[int]
    out: Path


_WORKER_CACHE: dict = {}


def worker_context() -> tuple[ObjectLibrary, HandSpec]:
    """The object library and the hand, loaded once per worker process."""
    if "library" not in _WORKER_CACHE:
        _WORKER_CACHE.update(library=ObjectLibrary.default(), hand=HandSpec.load())
    return _WORKER_CACHE["library"], _WORKER_CACHE["hand"]


@contextlib.contextmanager
def torch_threads(n: int):
    """Runs the block with ``n`` torch threads, then restores the previous count."""
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def propose_grasps(method: str, asset: ObjectAsset, hand: HandSpec, candidates: int, grasps: int,
                   seed: int) -> RankedGrasps:
    """The ranked grasps of the registered method ``method`` for one object, from the object's
    own generator (`object_rng`), so a run and its resume propose the same grasps. Torch runs
    on one thread: a worker per core, and results that do not depend on the thread count."""
    request = GraspRequest(asset.points_O, asset.normals_O, asset, hand, candidates, grasps,
                           object_rng(seed, asset.id))
    with torch_threads(1):
        return make_method(method).propose(request)


def _station_config(settings: EvalSettings):
    config = load_station_config(settings.config)
    if settings.time_step is not None:
        config.plant.time_step = settings.time_step
    return config


def _evaluate_object(task: _ObjectTask) -> tuple[str, list[dict], str | None]:
    """Runs one object's G grasps in a worker; returns (id, records, error reason or None)."""
    settings = task.settings
    try:
        library, hand = worker_context()
        asset = library.load(task.object_id)
        ranked = propose_grasps(settings.method, asset, hand, settings.candidates, settings.grasps, settings.seed)
        runner = RolloutRunner(hand, asset, _station_config(settings), record_period=settings.tactile_period)
    except Exception as error:  # one bad object is recorded and the run goes on
        return task.object_id, [], f"{type(error).__name__}: {error}"
    records = []
    for index, q in enumerate(ranked.q):
        if index in task.skip:
            continue
        try:
            result = runner.run(q, disturbance=settings.disturbance)
        except ValueError as error:  # a malformed grasp is recorded and the object goes on
            result = RolloutResult(q, GraspOutcome(False, INVALID, detail=str(error)), float("nan"))
        record = result.to_record()
        if settings.store_tactile and result.signature is not None:
            record["tactile_file"] = _store_tactile(task.out, asset.id, index, result)
        records.append({"object_id": asset.id, "category": asset.category, "split": asset.split,
                        "grasp_index": index, "score": float(ranked.scores[index]),
                        "protocol_version": runner.config.protocol.version, **record})
    return task.object_id, records, None


def _store_tactile(out: Path, object_id: str, index: int, result: RolloutResult) -> str:
    """Writes a grasp's tactile arrays atomically; returns the path relative to ``out``."""
    relative = Path("tactile") / object_id.replace("/", "__") / f"grasp_{index:03d}.npz"
    path = out / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = result.signature.arrays()
    if result.series is not None:
        arrays.update(result.series.arrays())
    temporary = path.with_suffix(".tmp")
    with open(temporary, "wb") as f:
        np.savez_compressed(f, **arrays)
    os.replace(temporary, path)
    return str(relative)


def run_evaluation(settings: EvalSettings, out: Path, workers: int | None = None,
                   progress: bool = True, ray_address: str | None = None) -> dict:
    """Runs (or resumes) an evaluation into ``out`` and returns its summary; objects go to
    ``workers`` processes here, or to the Ray cluster at ``ray_address`` (see `run_tasks`)."""
    out.mkdir(parents=True, exist_ok=True)
    library = ObjectLibrary.default()
    object_ids = list(settings.object_ids) if settings.object_ids else select_objects(
        library, settings.split, settings.objects, settings.seed)
    settings = dataclasses.replace(settings, object_ids=tuple(object_ids))
    wanted = dataclasses.asdict(settings)
    wanted["object_ids"] = list(object_ids)
    claim_manifest(out / "run.json", wanted, "a different run")
    grasps_path, errors_path = out / "grasps.jsonl", out / "errors.jsonl"
    records = read_jsonl(grasps_path)
    errors = read_jsonl(errors_path)
    done: dict[str, set[int]] = {}
    for record in records:
        done.setdefault(record["object_id"], set()).add(record["grasp_index"])
    failed = {e["object_id"] for e in errors}
    tasks = [_ObjectTask(oid, settings, frozenset(done.get(oid, ())), out)
             for oid in object_ids if oid not in failed and len(done.get(oid, ())) < settings.grasps]
    total = len(object_ids) * settings.grasps
    bar = tqdm(total=total, initial=len(records), unit="grasp", disable=not progress, desc=settings.method)
    workers = max(1, min(workers or os.cpu_count() or 1, len(tasks) or 1))
    for object_id, new_records, error in run_tasks(_evaluate_object, tasks, workers, ray_address):
        if error is not None:
            append_jsonl(errors_path, [{"object_id": object_id, "reason": error}])
            errors.append({"object_id": object_id, "reason": error})
            bar.write(f"object '{object_id}' skipped: {error}")
        append_jsonl(grasps_path, new_records)
        records.extend(new_records)
        bar.update(len(new_records))
    bar.close()
    summary = summarize(records, settings.disturbance, seed=settings.seed)
    summary.update(protocol_version=load_station_config(settings.config).protocol.version,
                   method=settings.method, split=settings.split, object_errors=len(errors))
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
