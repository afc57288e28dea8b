"""Committed grasps re-executed on this machine: how many outcomes flip, and how many are stable.

    python benchmarks/outcome_stability.py [--runs results/tables/unseen/*] [--grasps 200]
        [--perturbations 8] [--seed 0] [--workers N] [--out runs/outcome_stability]

For each run folder (its ``grasps.jsonl``: per-grasp records of ``palmgrasp eval``), a seeded
sample of ``--grasps`` records is executed again under protocol v1 (settle, close, hold; no
disturbance test) on this machine and CPU, from the recorded q:
- a **flip** is a re-executed outcome whose reason differs from the record's; each is printed
  with its displacement before (the record's) and here;
- the grasp is **stable** when each of ``--perturbations`` tiny perturbed starts
  (`diagrams.protocol.stability`: 0.5 mm, 5 mrad, 5 mrad per joint) gives the re-executed
  reason. The **stable SR** is the share of grasps that held and are stable: a success that
  another CPU could turn into a failure does not count (docs/protocol.md, Metrics).

Printed per run: the grasps re-executed, the flips, SR recorded and here, the stable share and
the stable SR, each with a 95% bootstrap interval over objects, and the core-s per rollout;
then the totals. Each machine that runs it adds evidence: keep the output with the machine's
CPU (printed first). Resumable: an object's records are written once all its grasps are done;
one command per ``--out`` at a time.
"""

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from diagrams.protocol.outcome import SUCCESS
from diagrams.protocol.rollout import RolloutRunner
from diagrams.protocol.stability import StabilityConfig, outcome_stability
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import format_share, success_rates
from diagrams.runs.objects import worker_context
from diagrams.runs.resumable import resume_object_records
from diagrams.station.config import load_station_config

UNSEEN_TABLES = Path("results/tables/unseen")


def sample_records(runs: list[Path], count: int, seed: int) -> list[dict]:
    """A seeded sample of ``count`` records of each run (all where it holds fewer), each with
    its ``run`` (the folder) added; a run without records is a ValueError naming it."""
    sample = []
    for run in runs:
        records = read_jsonl(run / "grasps.jsonl")
        if not records:
            raise ValueError(f"--runs {run}: no per-grasp records in {run / 'grasps.jsonl'}")
        chosen = np.random.default_rng(seed).permutation(len(records))[:count]
        sample += [{**records[i], "run": str(run)} for i in sorted(chosen)]
    return sample


def cpu_name() -> str:
    """This machine's CPU model (for the evidence each machine adds)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _object_records(task: tuple) -> tuple[str, list[dict], str | None]:
    """(id, one record per sampled grasp of this object, error), in a worker; the task holds
    the sampled records of every object by id."""
    object_id, by_object, perturbations, seed = task
    grasps = by_object[object_id]
    try:
        library, hand = worker_context()
        runner = RolloutRunner(hand, library.load(object_id), load_station_config())
        config = StabilityConfig(count=perturbations, seed=seed)
        records = []
        for grasp in grasps:
            cpu0 = time.process_time()
            here = outcome_stability(runner, np.asarray(grasp["q"]), config)
            records.append({
                "object_id": object_id, "source": grasp["source"], "category": grasp["category"],
                "run": grasp["run"], "grasp_index": grasp["grasp_index"],
                "recorded_reason": grasp["reason"], "recorded_displacement": grasp["displacement"],
                "reason": here.reason, "displacement": here.displacement, "success": here.reason == SUCCESS,
                "stable": here.stable, "perturbed_reasons": list(here.perturbed_reasons),
                "perturbed_displacements": list(here.perturbed_displacements),
                "cpu_s_per_rollout": (time.process_time() - cpu0) / (1 + perturbations)})
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    return object_id, records, None


def _millimetres(value) -> str:
    return "n/a" if value is None or not np.isfinite(value) else f"{1000 * value:.1f} mm"


def report(records: list[dict], seed: int) -> None:
    """The per-run and total lines of the module doc."""
    for run in [*dict.fromkeys(r["run"] for r in records), None]:
        group = [r for r in records if run is None or r["run"] == run]
        flips = [r for r in group if r["reason"] != r["recorded_reason"]]
        shares = {name: success_rates([{**r, "success": held(r)} for r in group], seed=seed) for name, held in (
            ("SR recorded", lambda r: r["recorded_reason"] == SUCCESS), ("SR here", lambda r: r["success"]),
            ("stable share", lambda r: r["stable"]), ("stable SR", lambda r: r["success"] and r["stable"]))}
        objects = len({r["object_id"] for r in group})
        print(f"{Path(run).name if run else 'all runs':<22} {len(group)} grasps on {objects} objects, {len(flips)} "
              f"flips; " + "; ".join(f"{name} {format_share(rates['sr'], rates['sr_ci95'])}"
                                     for name, rates in shares.items())
              + f"; {np.mean([r['cpu_s_per_rollout'] for r in group]):.2f} core-s per rollout")
        if run is not None:
            for r in flips:
                print(f"{'':<24}flip {r['object_id']} grasp {r['grasp_index']}: {r['recorded_reason']} "
                      f"({_millimetres(r['recorded_displacement'])}) -> {r['reason']} "
                      f"({_millimetres(r['displacement'])}); stable here: {r['stable']}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, nargs="+", default=sorted(UNSEEN_TABLES.glob("*/")),
                        help="run folders with grasps.jsonl (default: every run of results/tables/unseen)")
    parser.add_argument("--grasps", type=int, default=200, help="records sampled per run")
    parser.add_argument("--perturbations", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/outcome_stability"))
    args = parser.parse_args()
    if not args.runs:
        parser.error("--runs: no run folders given (and no results/tables/unseen here)")
    if args.grasps < 1 or args.perturbations < 1:
        parser.error(f"--grasps {args.grasps}, --perturbations {args.perturbations}: each must be at least 1")
    sample = sample_records(args.runs, args.grasps, args.seed)
    by_object: dict[str, list[dict]] = {}
    for record in sample:
        by_object.setdefault(record["object_id"], []).append(record)
    settings = {"runs": [str(r) for r in args.runs], "grasps": args.grasps, "perturbations": args.perturbations,
                "seed": args.seed}
    print(f"this machine: {cpu_name()}")
    records = resume_object_records(_object_records, list(by_object), (by_object, args.perturbations, args.seed),
                                    args.out, settings, args.workers)
    report(records, args.seed)


if __name__ == "__main__":
    main()
