"""Stored per-grasp records executed again: on this machine, under another station config (a
stress configuration), and from tiny perturbed starts (`diagrams.protocol.stability`).

`sample_records` and `records_on_objects` choose records of run folders (``grasps.jsonl`` of
``palmgrasp eval``); `reexecute_object` executes one object's chosen records under protocol v1's
phases (no disturbance test) with the station config it is given, in a worker of
`diagrams.runs.resumable.resume_object_records`. Each result record keeps the stored reason
and displacement beside the new ones, so a change (a flip between machines, or the effect of
a stress) is read off one record.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from diagrams.protocol.outcome import SUCCESS
from diagrams.protocol.rollout import RolloutRunner
from diagrams.protocol.stability import StabilityConfig, outcome_stability
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.objects import worker_context
from diagrams.station.config import station_config_from_yaml


def run_records(run: Path) -> list[dict]:
    """The records of run folder ``run``, each with ``run`` (the folder) added; a run without
    records is a ValueError naming it."""
    records = read_jsonl(Path(run) / "grasps.jsonl")
    if not records:
        raise ValueError(f"run '{run}': no per-grasp records in {Path(run) / 'grasps.jsonl'}")
    return [{**record, "run": str(run)} for record in records]


def sample_records(runs: list[Path], count: int, seed: int) -> list[dict]:
    """A seeded sample of ``count`` records of each run (all where it holds fewer), in their order."""
    sample = []
    for run in runs:
        records = run_records(run)
        chosen = np.random.default_rng(seed).permutation(len(records))[:count]
        sample += [records[i] for i in sorted(chosen)]
    return sample


def records_on_objects(runs: list[Path], object_ids: list[str]) -> list[dict]:
    """Every record of each run on ``object_ids``."""
    wanted = set(object_ids)
    return [record for run in runs for record in run_records(run) if record["object_id"] in wanted]


def by_object(records: list[dict]) -> dict[str, list[dict]]:
    """``records`` grouped by object id, in their order."""
    groups: dict[str, list[dict]] = {}
    for record in records:
        groups.setdefault(record["object_id"], []).append(record)
    return groups


def _finite(value: float) -> float | None:
    """A displacement as records hold it: None where the grasp was not simulated (NaN)."""
    return float(value) if np.isfinite(value) else None


def reexecute_object(task: tuple) -> tuple[str, list[dict], str | None]:
    """(object_id, one result per stored record of the object, error) for task
    (object_id, records by object id, station config YAML, perturbations, seed). With
    ``perturbations`` > 0 each grasp also runs from that many perturbed starts
    (`StabilityConfig`), and ``stable`` says whether all of them gave its reason (None without
    perturbations)."""
    object_id, grouped, station_yaml, perturbations, seed = task
    try:
        library, hand = worker_context()
        runner = RolloutRunner(hand, library.load(object_id), station_config_from_yaml(station_yaml))
        results = []
        for stored in grouped[object_id]:
            cpu0 = time.process_time()
            q = np.asarray(stored["q"], dtype=float)
            if perturbations:
                here = outcome_stability(runner, q, StabilityConfig(count=perturbations, seed=seed))
                reason, displacement, stable = here.reason, here.displacement, here.stable
                perturbed = list(here.perturbed_reasons), list(here.perturbed_displacements)
            else:
                outcome = runner.run(q).outcome
                reason, displacement, stable, perturbed = outcome.reason, outcome.displacement, None, ([], [])
            results.append({
                "object_id": object_id, "source": stored["source"], "category": stored["category"],
                "run": stored["run"], "grasp_index": stored["grasp_index"],
                "recorded_reason": stored["reason"], "recorded_displacement": stored["displacement"],
                "reason": reason, "displacement": _finite(displacement), "success": reason == SUCCESS,
                "stable": stable, "perturbed_reasons": perturbed[0],
                "perturbed_displacements": [_finite(d) for d in perturbed[1]],
                "cpu_s_per_rollout": (time.process_time() - cpu0) / (1 + perturbations)})
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    return object_id, results, None
