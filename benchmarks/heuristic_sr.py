"""Prints the heuristic's SR and robust SR on the seen and unseen splits.

    python benchmarks/heuristic_sr.py [--objects 100] [--grasps 8] [--out runs/heuristic]

Resumable: the same command continues an interrupted run.
"""

import argparse
from pathlib import Path

from diagrams.evaluation import EvalSettings, run_evaluation


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--out", type=Path, default=Path("runs/heuristic"))
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    rates = {}
    for split in ("seen", "unseen"):
        summary = run_evaluation(EvalSettings("heuristic", split, args.objects, args.grasps, 64),
                                 args.out / split, workers=args.workers)
        rates[split] = summary["sr"]
        print(f"{split}: SR {100 * summary['sr']:.1f}% (95% CI {100 * summary['sr_ci95'][0]:.1f}-"
              f"{100 * summary['sr_ci95'][1]:.1f}), robust SR {100 * summary['robust_sr']:.1f}%, "
              f"{summary['objects']} objects, {summary['grasps']} grasps, "
              f"{summary['core_seconds_per_rollout']:.2f} core-s per rollout, reasons {summary['reasons']}, "
              f"object errors {summary['object_errors']}")
    print(f"seen-unseen gap: {100 * (rates['seen'] - rates['unseen']):+.1f} points")


if __name__ == "__main__":
    main()
