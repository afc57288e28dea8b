"""``palmgrasp eval``: grasps of one method on a split (or, with ``objects_dir``, on every mesh
file in a folder: split 'user', `object_models.user_mesh.UserMeshes`), executed under protocol
v1 in worker processes, written as per-grasp JSONL and a summary; an interrupted run resumes.

The fair-comparison rule holds by construction (``docs/protocol.md``): a method gets only its
`GraspRequest` (cloud, budget, G, seed, a phase 1-3 verifier; the SDF when it declares
``needs_geometry``), exactly G of its grasps are executed, and an object on which it raises
or returns another number counts as G failed grasps with reason ``method_error``.

Files in the output directory:
- ``run.json``: the run's settings, with the station config's full text, its sha256, the
  protocol label and ``weights``, the sha256 of every weights file the method loads (with
  ``objects_dir``: ``objects_dir_files``, each file's sha256); a resumed run must match them,
  and it refuses records of another config or object, or a second record of one grasp.
- ``.palmgrasp.lock`` while a run writes (`diagrams.runs.run_lock`): a second run into the
  same directory is refused, naming the first's pid.
- ``grasps.jsonl``: one record per executed grasp (object id, category, split, source, grasp
  index, q, success, reason, displacement, penetration, closing time, disturbance, the
  rollout's timings, the verifier's counts and core-seconds for the object, ``propose_cpu_s``
  (the core-seconds of the object's whole proposal, verification included),
  ``method_detail`` (the method's `RankedGrasps.details` of the grasp), the protocol label and
  the config's sha256).
- ``errors.jsonl``: one record per object that could not be loaded or simulated at all,
  with its reason (a method's failure is not one of them: it is G records).
- ``summary.json`` (strict JSON): the metrics of ``diagrams.runs.metrics.summarize`` (SR
  overall and per source in ``by_source``; a value that cannot be computed is null, with its
  reason in ``null_reasons``), the protocol label
  (``v1``, or ``v1-modified`` with ``protocol_differences``) and the verifier's totals.
- with ``store_tactile``: ``tactile/<object>/grasp_<k>.npz`` per simulated grasp, the settled
  tactile signature (pressure (T,), n_O (T, 3), contact_wrenches (16, 6)) and, with
  ``tactile_period``, its time series up to the end of closing (``series_*`` arrays); the
  arrays come back with the worker's result and the driver writes them.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from diagrams.methods.interface import GraspMethod
from diagrams.protocol.outcome import INVALID, METHOD_ERROR, GraspOutcome
from diagrams.protocol.rollout import RolloutResult, RolloutRunner
from diagrams.runs.jsonl import append_jsonl, read_jsonl, write_json
from diagrams.runs.manifest import check_method_and_split, claim_manifest, load_method, resolve_station_config
from diagrams.runs.metrics import summarize
from diagrams.runs.object_tasks import ObjectResult, ObjectTask, run_object_tasks, worker_count
from diagrams.runs.objects import select_objects, worker_context
from diagrams.runs.parallel import check_workers, ray_connection
from diagrams.runs.propose import propose_grasps
from diagrams.station.config import protocol_label, station_config_digest, station_config_from_yaml
from object_models import ObjectLibrary
from object_models.user_mesh import SPLIT as USER_SPLIT
from object_models.user_mesh import UserMeshes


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
    station_config: str | None = None
    store_tactile: bool = False
    tactile_period: float | None = None
    object_ids: tuple[str, ...] | None = None
    objects_dir: str | None = None  # every mesh file in it, split USER_SPLIT; ``objects``: their count (0: not yet)

    def __post_init__(self):
        if self.objects_dir is None:
            check_method_and_split(self.method, self.split, "--method")
        else:
            check_method_and_split(self.method, self.split, "--method", splits=(USER_SPLIT,))
            object.__setattr__(self, "objects_dir", str(Path(self.objects_dir).resolve()))
        resolve_station_config(self)
        if self.tactile_period is not None and not (self.store_tactile and self.tactile_period > 0):
            raise ValueError(f"--tactile-period {self.tactile_period}: needs --store-tactile and a positive period")
        uncounted = self.objects_dir is not None and self.objects == 0  # run_evaluation counts the files
        if (self.objects <= 0 and not uncounted) or self.grasps <= 0 or self.candidates < self.grasps:
            raise ValueError(f"need --objects > 0, --grasps > 0 and --candidates >= --grasps; got "
                             f"{self.objects}, {self.grasps}, {self.candidates}")

    @property
    def config_sha256(self) -> str:
        return station_config_digest(self.station_config)

    @property
    def protocol(self) -> tuple[str, dict]:
        """(label, differences from v1) of the run's station config (`protocol_label`)."""
        return protocol_label(station_config_from_yaml(self.station_config))


@dataclasses.dataclass(frozen=True)
class _ObjectWork:
    """An object task's payload. ``method`` is the method's class, pickled by reference, so a
    worker process imports the module that defines (and registers) it: a method of one's own
    must live in an importable module to run in worker processes. ``skip``: the grasp indices
    a resumed run already holds."""

    settings: EvalSettings
    method: Callable[[], GraspMethod]
    skip: frozenset[int]


@dataclasses.dataclass
class _Graded:
    """An evaluated object's records and the tactile arrays of each stored grasp index
    (written by the driver)."""

    records: list[dict]
    tactile: dict[int, dict[str, np.ndarray]]


def _evaluate_object(task: ObjectTask) -> ObjectResult:
    """Runs one object's G grasps in a worker."""
    settings, work = task.payload.settings, task.payload
    try:
        objects, hand = worker_context(settings.objects_dir)
        asset = objects.load(task.object_id)
        config = station_config_from_yaml(settings.station_config)
        runner = RolloutRunner(hand, asset, config, record_period=settings.tactile_period)
    except Exception as error:  # one bad object is recorded and the run goes on
        return ObjectResult(task.object_id, error=f"{type(error).__name__}: {error}")
    label, _ = protocol_label(config)
    common = {"object_id": asset.id, "category": asset.category, "split": asset.split,
              "source": asset.source, "protocol_version": label,
              "config_sha256": settings.config_sha256}
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        ranked, counts = propose_grasps(work.method(), asset, hand, config, settings.candidates, settings.grasps,
                                        settings.seed)
    except Exception as error:  # the method failed on this object: G failed grasps, and the run goes on
        failed = method_error_record(f"{type(error).__name__}: {error}", settings.disturbance,
                                      time.perf_counter() - wall0, time.process_time() - cpu0)
        records = [{**common, "grasp_index": index, **failed} for index in range(settings.grasps)
                   if index not in work.skip]
        return ObjectResult(task.object_id, _Graded(records, {}), len(records))
    propose_cpu_s = time.process_time() - cpu0
    records, tactile = [], {}
    for index, q in enumerate(ranked.q):
        if index in work.skip:
            continue
        try:
            result = runner.run(q, disturbance=settings.disturbance)
        except ValueError as error:  # a malformed grasp is recorded and the object goes on
            result = RolloutResult(q, GraspOutcome(False, INVALID, detail=str(error)), float("nan"))
        record = {**common, "grasp_index": index, "score": _finite(ranked.scores[index]), "verifier": counts,
                  "propose_cpu_s": propose_cpu_s, "method_detail": ranked.detail(index), **result.to_record()}
        if settings.store_tactile and result.signature is not None:
            tactile[index] = result.signature.arrays()
            if result.series is not None:
                tactile[index].update(result.series.arrays())
            record["tactile_file"] = str(_tactile_path(asset.id, index))
        records.append(record)
    return ObjectResult(task.object_id, _Graded(records, tactile), len(records))


def _finite(value) -> float | None:
    return float(value) if np.isfinite(value) else None


def method_error_record(detail: str, disturbance: bool, wall_s: float, cpu_s: float) -> dict:
    """The record of a grasp the method never produced: failed, reason ``method_error``
    (``score`` and ``verifier`` None)."""
    result = RolloutResult(None, GraspOutcome(False, METHOD_ERROR, detail=detail), float("nan"),
                           robust=False if disturbance else None, wall_s=wall_s, cpu_s=cpu_s)
    return {"score": None, "verifier": None, **result.to_record()}


def _tactile_path(object_id: str, index: int) -> Path:
    """Where a grasp's tactile arrays go, relative to the run's directory."""
    return Path("tactile") / object_id.replace("/", "__") / f"grasp_{index:03d}.npz"


def _write_tactile(out: Path, relative: str, arrays: dict[str, np.ndarray]) -> None:
    """Writes a grasp's tactile arrays atomically (in the driver, never on a worker's disk)."""
    path = out / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".tmp")
    with open(temporary, "wb") as f:
        np.savez_compressed(f, **arrays)
    os.replace(temporary, path)


def _check_records(records: list[dict], path: Path, settings: EvalSettings) -> None:
    """Every record of a resumed run must come from this run's config and object list, and be
    the only one of its (object, grasp index)."""
    wanted = set(settings.object_ids)
    seen: dict[tuple, int] = {}
    for line, record in enumerate(records, start=1):
        if record.get("config_sha256") != settings.config_sha256:
            raise ValueError(f"{path} line {line}: a record of another station config "
                             f"(config_sha256 {record.get('config_sha256')}, this run {settings.config_sha256})")
        if record.get("object_id") not in wanted:
            raise ValueError(f"{path} line {line}: object '{record.get('object_id')}' is not one of this run's")
        key = (record.get("object_id"), record.get("grasp_index"))
        if key in seen:
            raise ValueError(f"{path} line {line}: a second record of object '{key[0]}' grasp {key[1]} (the "
                             f"first is line {seen[key]}); two runs wrote into this directory at once")
        seen[key] = line


def run_manifest(settings: EvalSettings, weights: dict[str, str]) -> tuple[EvalSettings, dict]:
    """The settings with their object list resolved, and their run's manifest (``run.json``)
    with the digests of the method's ``weights`` (`load_method`), which a resumed run must match."""
    user_meshes = UserMeshes(Path(settings.objects_dir)) if settings.objects_dir is not None else None
    if user_meshes is not None:
        object_ids = user_meshes.ids()
    elif settings.object_ids:
        object_ids = list(settings.object_ids)
    else:
        object_ids = select_objects(ObjectLibrary.default(), settings.split, settings.objects, settings.seed)
    settings = dataclasses.replace(settings, object_ids=tuple(object_ids), objects=len(object_ids))
    wanted = dataclasses.asdict(settings)
    wanted.update(object_ids=list(object_ids), config_sha256=settings.config_sha256,
                  protocol_version=settings.protocol[0], weights=weights)
    if user_meshes is not None:  # a resume refuses a folder whose files changed
        wanted["objects_dir_files"] = user_meshes.files
    return settings, wanted


def run_evaluation(settings: EvalSettings, out: Path, workers: int | None = None,
                   progress: bool = True, ray_address: str | None = None) -> dict:
    """Runs (or resumes) an evaluation into ``out`` and returns its summary; objects go to
    ``workers`` processes here, or to the Ray cluster at ``ray_address`` (see `run_tasks`).
    Every run-wide setting is checked before anything is written: the worker count, the
    method (built, its weights loaded and their digests recorded in ``run.json``), the
    objects, the Ray cluster (connected), the output directory (claimed and locked for the run)."""
    check_workers(workers)
    method, weights = load_method(settings.method, "--method")
    settings, wanted = run_manifest(settings, weights)
    object_ids = settings.object_ids
    label, differences = settings.protocol
    out = Path(out)
    with ray_connection(ray_address, worker_count(workers, len(object_ids))), \
            claim_manifest(out / "run.json", wanted, "a different run"):
        grasps_path, errors_path = out / "grasps.jsonl", out / "errors.jsonl"
        records = read_jsonl(grasps_path)
        _check_records(records, grasps_path, settings)
        errors = read_jsonl(errors_path)
        done: dict[str, set[int]] = {}
        for record in records:
            done.setdefault(record["object_id"], set()).add(record["grasp_index"])
        failed = {e["object_id"] for e in errors}
        tasks = [ObjectTask(oid, _ObjectWork(settings, method, frozenset(done.get(oid, ()))))
                 for oid in object_ids if oid not in failed and len(done.get(oid, ())) < settings.grasps]

        def write(result: ObjectResult) -> None:
            if result.error is not None:
                errors.append({"object_id": result.object_id, "reason": result.error})
                return
            graded = result.value
            for record in graded.records:
                if record["grasp_index"] in graded.tactile:
                    _write_tactile(out, record["tactile_file"], graded.tactile[record["grasp_index"]])
            append_jsonl(grasps_path, graded.records)
            records.extend(graded.records)

        run_object_tasks(_evaluate_object, tasks, write, workers=workers, total=len(object_ids) * settings.grasps,
                         done=len(records), unit="grasp", desc=settings.method, errors_path=errors_path,
                         ray_address=ray_address, progress=progress, progress_label="verified")
        summary = summarize(records, settings.disturbance, seed=settings.seed)
        summary.update(protocol_version=label, protocol_differences=differences,
                       config_sha256=settings.config_sha256, method=settings.method, split=settings.split,
                       object_errors=len(errors), verifier=_verifier_totals(records))
        write_json(out / "summary.json", summary)
    return summary


def _verifier_totals(records: list[dict]) -> dict[str, int]:
    """The verification the method ran, summed over objects (each object's counts once)."""
    per_object = {r["object_id"]: r["verifier"] for r in records if r.get("verifier")}
    totals: dict[str, int] = {}
    for counts in per_object.values():
        for key, value in counts.items():
            totals[key] = totals.get(key, 0) + value
    return totals
