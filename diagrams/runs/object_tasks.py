"""The one loop of every per-object run (evaluation, dataset build, the disturbance test):
tasks to workers (`diagrams.runs.parallel.run_tasks`), results back as they finish, a
progress bar, and an object that could not be done at all recorded with its reason while the
run goes on.

A run hands `run_object_tasks` its `ObjectTask`s and a module-level ``work`` function that
turns one into an `ObjectResult` in a worker (``error`` set, and nothing else, when the object
could not be done); the driver's ``on_result`` writes each result's files. An object whose
worker process kept dying comes back as an `ObjectResult` with the reason, like any other
failed object. Workers may call `diagrams.runs.parallel.report_progress` while they work:
``on_progress`` then hears it in the driver (shown on the bar's postfix), for work that is
not yet a result, such as the candidates a method verifies.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from tqdm import tqdm

from diagrams.runs.jsonl import append_jsonl
from diagrams.runs.parallel import capped_workers, check_workers, run_tasks


@dataclasses.dataclass(frozen=True)
class ObjectTask:
    """One object's work: its id and the run's ``payload`` (picklable: settings, the method's
    class, the grasps to run)."""

    object_id: str
    payload: Any


@dataclasses.dataclass
class ObjectResult:
    """What a worker sends back for one object: ``value`` (records, a shard, ...), how many
    ``units`` of the bar it finishes, or the ``error`` that kept the object from being done."""

    object_id: str
    value: Any = None
    units: int = 0
    error: str | None = None


def worker_count(workers: int | None, tasks: int) -> int:
    """Processes for ``tasks`` tasks: ``workers`` (None: every core), at most one per core
    (`capped_workers`) and one per task."""
    return max(1, min(capped_workers(workers)[0], tasks or 1))


def run_object_tasks(work: Callable[[ObjectTask], ObjectResult], tasks: Iterable[ObjectTask],
                     on_result: Callable[[ObjectResult], None], *, workers: int | None, total: int,
                     done: int, unit: str, desc: str, errors_path: Path | None = None,
                     ray_address: str | None = None, progress: bool = True,
                     progress_label: str | None = None) -> int:
    """Runs ``work`` on every task and calls ``on_result`` with each result as it finishes
    (failed objects too); returns the number of worker processes used. The bar counts ``unit``s
    from ``done`` of ``total``; a failed object is appended to ``errors_path`` (when given) as
    ``{"object_id", "reason"}`` and named on the bar. ``progress_label``: the name of what
    workers report with `report_progress`, counted on the bar's postfix."""
    check_workers(workers)
    tasks = list(tasks)
    count = worker_count(workers, len(tasks))
    note = capped_workers(workers)[1]
    if note is not None and (ray_address is None or ray_address == "local"):
        print(note, file=sys.stderr)
    bar = tqdm(total=total, initial=done, unit=unit, disable=not progress, desc=desc)
    reported = 0

    def on_progress(units: int) -> None:
        nonlocal reported
        reported += units
        bar.set_postfix({progress_label: reported})

    def lost(task: ObjectTask, reason: str) -> ObjectResult:
        return ObjectResult(task.object_id, error=reason)

    try:
        for result in run_tasks(work, tasks, count, ray_address, on_lost=lost,
                                on_progress=on_progress if progress_label else None):
            if result.error is not None:
                if errors_path is not None:
                    append_jsonl(errors_path, [{"object_id": result.object_id, "reason": result.error}])
                bar.write(f"object '{result.object_id}' skipped: {result.error}")
            on_result(result)
            bar.update(result.units)
    finally:
        bar.close()
    return count
