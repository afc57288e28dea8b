"""Agreement between Drake (protocol v1) and the MuJoCo judge on committed grasps.

    python benchmarks/mujoco_agreement.py [--runs results/tables/unseen/*] [--grasps 200] [--seed 0]
        [--workers N] [--settings mujoco_judge/settings_v1.json] [--out runs/mujoco_agreement]

For each run folder (its ``grasps.jsonl``: per-grasp records of ``palmgrasp eval``), a seeded
sample of ``--grasps`` of the records that protocol v1 simulated (a pre-check failure or a
method error was never simulated, and is not judged again) is judged in MuJoCo with the frozen
settings (`mujoco_judge.settings`: calibrated on the selection holdout only).

Printed per run: the 2x2 confusion matrix (Drake x MuJoCo), Cohen's kappa, SR in each engine
with a 95% bootstrap interval over objects, MuJoCo's core-s per rollout beside Drake's recorded
``cpu_s`` (measured on the machine that made the records); then over all runs, whether the runs
rank in the same order by SR in both engines, and Kendall's tau between the two SRs.
Resumable per object; one command per ``--out`` at a time.
"""

import argparse
import time
from pathlib import Path

import numpy as np
from scipy.stats import kendalltau

from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import format_share, success_rates
from diagrams.runs.objects import worker_context
from diagrams.runs.resumable import resume_object_records
from mujoco_judge.agreement import cohen_kappa, confusion, format_confusion
from mujoco_judge.settings import SETTINGS_FILE, load_settings
from mujoco_judge.stored import judge_stored, simulated

UNSEEN_TABLES = Path("results/tables/unseen")
KEPT = ("object_id", "source", "category", "grasp_index", "success", "reason", "displacement", "cpu_s")


def sample_records(run: Path, count: int, seed: int) -> tuple[list[dict], int]:
    """A seeded sample of ``count`` of the run's simulated records (all where it holds fewer),
    each with its ``run`` added, and how many records were never simulated; a run without
    records is a ValueError naming it."""
    records = read_jsonl(run / "grasps.jsonl")
    if not records:
        raise ValueError(f"--runs {run}: no per-grasp records in {run / 'grasps.jsonl'}")
    judged = simulated(records)
    chosen = np.random.default_rng(seed).permutation(len(judged))[:count]
    return [{**judged[i], "run": str(run)} for i in sorted(chosen)], len(records) - len(judged)


def _object_records(task: tuple) -> tuple[str, list[dict], str | None]:
    """(id, one record per sampled grasp of this object with MuJoCo's verdict, error), in a
    worker; the task holds the sampled records of every object by id."""
    object_id, by_object, settings_path = task
    t0 = time.perf_counter()
    try:
        library, hand = worker_context()
        grasps = by_object[object_id]
        judged = judge_stored(hand, library.load(object_id), grasps, load_settings(settings_path))
        records = [{**{k: g[k] for k in KEPT}, "run": g["run"], **j} for g, j in zip(grasps, judged)]
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    held = sum(r["mujoco_success"] for r in records)
    print(f"{object_id}: {held}/{len(records)} held in MuJoCo, {sum(r['success'] for r in records)} in Drake "
          f"({time.perf_counter() - t0:.1f} s)", flush=True)
    return object_id, records, None


def report(records: list[dict], runs: list[Path], seed: int) -> None:
    """The per-run lines and the ranking of the module doc."""
    sr = {}
    for run in runs:
        group = [r for r in records if r["run"] == str(run)]
        if not group:
            continue
        matrix = confusion([r["success"] for r in group], [r["mujoco_success"] for r in group])
        kappa = cohen_kappa(matrix)
        drake = success_rates(group, seed=seed)
        mujoco = success_rates([{**r, "success": r["mujoco_success"]} for r in group], seed=seed)
        sr[run.name] = (drake["sr"], mujoco["sr"])
        print(f"{run.name}: {len(group)} grasps on {drake['objects']} objects; kappa "
              f"{'n/a' if kappa is None else f'{kappa:.3f}'}, agreement {100 * np.trace(matrix) / matrix.sum():.1f}%")
        print(f"    {format_confusion(matrix)}")
        print(f"    SR Drake {format_share(drake['sr'], drake['sr_ci95'])}; "
              f"SR MuJoCo {format_share(mujoco['sr'], mujoco['sr_ci95'])}")
        print(f"    core-s per rollout: MuJoCo {np.mean([r['mujoco_cpu_s'] for r in group]):.3f} here, "
              f"Drake {np.mean([r['cpu_s'] for r in group]):.3f} recorded")
    matrix = confusion([r["success"] for r in records], [r["mujoco_success"] for r in records])
    kappa = cohen_kappa(matrix)
    print(f"all runs: {len(records)} grasps; kappa {'n/a' if kappa is None else f'{kappa:.3f}'}; "
          f"{format_confusion(matrix)}")
    if len(sr) > 1:
        names = list(sr)
        by_drake = sorted(names, key=lambda n: -sr[n][0])
        by_mujoco = sorted(names, key=lambda n: -sr[n][1])
        tau = kendalltau([sr[n][0] for n in names], [sr[n][1] for n in names]).statistic
        print(f"ranking by SR, Drake:  {' > '.join(by_drake)}")
        print(f"ranking by SR, MuJoCo: {' > '.join(by_mujoco)}")
        print(f"same order: {by_drake == by_mujoco}; Kendall's tau {tau:.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, nargs="+", default=sorted(UNSEEN_TABLES.glob("*/")),
                        help="run folders with grasps.jsonl (default: every run of results/tables/unseen)")
    parser.add_argument("--grasps", type=int, default=200, help="simulated records sampled per run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--settings", type=Path, default=SETTINGS_FILE, help="the judge's settings file")
    parser.add_argument("--out", type=Path, default=Path("runs/mujoco_agreement"))
    args = parser.parse_args()
    if not args.runs:
        parser.error("--runs: no run folders given (and no results/tables/unseen here)")
    if args.grasps < 1:
        parser.error(f"--grasps {args.grasps}: must be at least 1")
    settings = load_settings(args.settings)
    by_object: dict[str, list[dict]] = {}
    for run in args.runs:
        sample, skipped = sample_records(run, args.grasps, args.seed)
        print(f"{run.name}: {len(sample)} grasps sampled ({skipped} records were never simulated)")
        for record in sample:
            by_object.setdefault(record["object_id"], []).append(record)
    manifest = {"runs": [str(r) for r in args.runs], "grasps": args.grasps, "seed": args.seed,
                "judge": settings.physics()}
    t0 = time.perf_counter()
    records = resume_object_records(_object_records, list(by_object), (by_object, str(args.settings)), args.out,
                                    manifest, args.workers)
    print(f"{len(records)} MuJoCo rollouts on hand ({time.perf_counter() - t0:.0f} s wall for those run now)")
    report(records, args.runs, args.seed)


if __name__ == "__main__":
    main()
