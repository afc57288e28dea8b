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

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from diagrams.runs.jsonl import append_jsonl, read_jsonl
from diagrams.runs.manifest import check_method_and_split, claim_manifest, resolve_station_config
from diagrams.runs.metrics import summarize
from diagrams.runs.objects import select_objects, worker_context
from diagrams.runs.parallel import run_tasks
from diagrams.runs.propose import propose_grasps
from diagrams.runs.rollout import RolloutResult, RolloutRunner
from diagrams.station.config import station_config_from_yaml
from diagrams.systems.outcome import INVALID, GraspOutcome
from object_models import ObjectLibrary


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

    def __post_init__(self):
        check_method_and_split(self.method, self.split, "--method")
        resolve_station_config(self)
        if self.tactile_period is not None and not (self.store_tactile and self.tactile_period > 0):
            raise ValueError(f"--tactile-period {self.tactile_period}: needs --store-tactile and a positive period")
        if self.objects <= 0 or self.grasps <= 0 or self.candidates < self.grasps:
            raise ValueError(f"need --objects > 0, --grasps > 0 and --candidates >= --grasps; got "
                             f"{self.objects}, {self.grasps}, {self.candidates}")


@dataclasses.dataclass(frozen=True)
class _ObjectTask:
    object_id: str
    settings: EvalSettings
    skip: frozenset[int]
    out: Path


def _evaluate_object(task: _ObjectTask) -> tuple[str, list[dict], str | None]:
    """Runs one object's G grasps in a worker; returns (id, records, error reason or None)."""
    settings = task.settings
    try:
        library, hand = worker_context()
        asset = library.load(task.object_id)
        ranked = propose_grasps(settings.method, asset, hand, settings.candidates, settings.grasps, settings.seed)
        runner = RolloutRunner(hand, asset, station_config_from_yaml(settings.station_config),
                               record_period=settings.tactile_period)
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
    summary.update(protocol_version=station_config_from_yaml(settings.station_config).protocol.version,
                   method=settings.method, split=settings.split, object_errors=len(errors))
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
