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
from pathlib import Path

import numpy as np

from diagrams.protocol.outcome import SUCCESS
from diagrams.runs.metrics import format_share, success_rates
from diagrams.runs.reexecution import by_object, reexecute_object, sample_records
from diagrams.runs.resumable import resume_object_records
from diagrams.station.config import resolve_station_yaml

UNSEEN_TABLES = Path("results/tables/unseen")


def cpu_name() -> str:
    """This machine's CPU model (for the evidence each machine adds)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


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
    grouped = by_object(sample_records(args.runs, args.grasps, args.seed))
    settings = {"runs": [str(r) for r in args.runs], "grasps": args.grasps, "perturbations": args.perturbations,
                "seed": args.seed}
    print(f"this machine: {cpu_name()}")
    records = resume_object_records(reexecute_object, list(grouped),
                                    (grouped, resolve_station_yaml(), args.perturbations, args.seed),
                                    args.out, settings, args.workers)
    report(records, args.seed)


if __name__ == "__main__":
    main()
