"""The six-direction disturbance test of a finished evaluation run, after the fact.

A run made without the disturbance test (``EvalSettings.disturbance`` False) already holds
everything the test needs: each executed grasp's q and outcome. `run_robustness` re-executes
every grasp that held, this time with the test (protocol v1: the hold repeated from the
settled state along the other five directions of O), in worker processes, and writes one
record per executed grasp to ``robust.jsonl`` in the run's directory:

- ``object_id``, ``grasp_index``, ``robust`` (True only when all six holds succeeded),
  ``disturbance`` (each direction's reason), ``cpu_s``;
- a grasp that failed its hold, or was never simulated, is not robust and is not re-run
  (``disturbance`` then holds only its stored reason under ``-z``);
- rollouts are deterministic, so a re-executed grasp must repeat its stored outcome; one that
  does not is not robust, and its record says so in ``mismatch``.

It is the same test as a run with ``disturbance`` True, for a fraction of the cost when only
some runs need it (the robust SR of a table's best rows). Resumable: an interrupted call goes
on from the grasps already in ``robust.jsonl``.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from diagrams.protocol.outcome import SUCCESS
from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.jsonl import append_jsonl, read_jsonl
from diagrams.runs.metrics import summarize
from diagrams.runs.object_tasks import ObjectResult, ObjectTask, run_object_tasks
from diagrams.runs.objects import worker_context
from diagrams.runs.parallel import check_workers
from diagrams.runs.run_lock import directory_lock
from diagrams.station.config import station_config_from_yaml

ROBUST_FILE = "robust.jsonl"


@dataclasses.dataclass(frozen=True)
class _HeldGrasps:
    """An object task's payload: the run's station config and objects folder, and the object's
    held grasps to re-execute, (grasp index, q) each."""

    station_config: str
    objects_dir: str | None
    grasps: tuple[tuple[int, tuple[float, ...]], ...]


def _disturb_object(task: ObjectTask) -> ObjectResult:
    """Re-executes one object's grasps with the disturbance test (in a worker); a lost
    object's grasps are not robust (`_lost`)."""
    held = task.payload
    objects, hand = worker_context(held.objects_dir)
    runner = RolloutRunner(hand, objects.load(task.object_id), station_config_from_yaml(held.station_config))
    records = []
    for index, q in held.grasps:
        result = runner.run(q, disturbance=True)
        record = {"object_id": task.object_id, "grasp_index": index, "robust": bool(result.robust),
                  "disturbance": result.disturbance, "cpu_s": result.cpu_s}
        if result.outcome.reason != SUCCESS:
            record.update(robust=False, mismatch=f"re-executed as '{result.outcome.reason}', stored '{SUCCESS}'")
        records.append(record)
    return ObjectResult(task.object_id, records, len(records))


def _lost(object_id: str, held: _HeldGrasps, reason: str) -> list[dict]:
    """The records of an object whose worker kept dying: its grasps are not robust."""
    return [{"object_id": object_id, "grasp_index": index, "robust": False, "disturbance": None,
             "cpu_s": None, "mismatch": f"the worker process was lost: {reason}"} for index, _ in held.grasps]


def run_robustness(run_dir: Path, workers: int | None = None, progress: bool = True) -> dict:
    """Runs (or resumes) the disturbance test on the run in ``run_dir`` and returns its
    `summarize` summary with robust SR (overall and per source) and ``mismatches``; it holds
    the run directory's lock (`directory_lock`) while it writes there."""
    check_workers(workers)
    run_dir = Path(run_dir)
    with directory_lock(run_dir):
        return _disturbance_test(run_dir, workers, progress)


def _disturbance_test(run_dir: Path, workers: int | None, progress: bool) -> dict:
    settings = json.loads((run_dir / "run.json").read_text())
    if settings["disturbance"]:
        raise ValueError(f"{run_dir}: this run already has the disturbance test in its records")
    records = read_jsonl(run_dir / "grasps.jsonl")
    if len(records) < settings["objects"] * settings["grasps"] - _lost_grasps(run_dir, settings):
        raise ValueError(f"{run_dir}: the run is not finished ({len(records)} of "
                         f"{settings['objects'] * settings['grasps']} grasps); run it to the end first")
    robust_path = run_dir / ROBUST_FILE
    tested = {(r["object_id"], r["grasp_index"]): r for r in read_jsonl(robust_path)}
    untested = [r for r in records if (r["object_id"], r["grasp_index"]) not in tested]
    failed = [_not_robust(r) for r in untested if r["reason"] != SUCCESS]
    append_jsonl(robust_path, failed)
    tested.update({(r["object_id"], r["grasp_index"]): r for r in failed})
    held: dict[str, list] = {}
    for record in untested:
        if record["reason"] == SUCCESS:
            held.setdefault(record["object_id"], []).append((record["grasp_index"], tuple(record["q"])))
    tasks = {oid: _HeldGrasps(settings["station_config"], settings["objects_dir"], tuple(grasps))
             for oid, grasps in held.items()}

    def write(result: ObjectResult) -> None:
        found = result.value if result.error is None else _lost(result.object_id, tasks[result.object_id],
                                                                  result.error)
        append_jsonl(robust_path, found)
        tested.update({(r["object_id"], r["grasp_index"]): r for r in found})

    run_object_tasks(_disturb_object, [ObjectTask(oid, work) for oid, work in tasks.items()], write,
                     workers=workers, total=len(records), done=len(tested), unit="grasp", desc="disturbance",
                     progress=progress)
    merged = [dict(r, **{k: tested[r["object_id"], r["grasp_index"]][k] for k in ("robust", "disturbance")})
              for r in records]
    summary = summarize(merged, disturbance=True, seed=settings["seed"])
    summary["mismatches"] = sum("mismatch" in r for r in tested.values())
    return summary


def _not_robust(record: dict) -> dict:
    """The test's record of a grasp that did not hold (nothing to re-execute)."""
    return {"object_id": record["object_id"], "grasp_index": record["grasp_index"], "robust": False,
            "disturbance": {"-z": record["reason"]}, "cpu_s": 0.0}


def _lost_grasps(run_dir: Path, settings: dict) -> int:
    """The grasps of the objects the run recorded in ``errors.jsonl`` (never executed)."""
    return settings["grasps"] * len(read_jsonl(run_dir / "errors.jsonl"))
