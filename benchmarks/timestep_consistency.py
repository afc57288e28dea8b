"""Prints heuristic SR (overall and per object source) at a 2 ms and a 1 ms time step on the
same fixed set of grasps.

    python benchmarks/timestep_consistency.py [--objects 25] [--grasps 8] [--out runs/timestep]

Protocol v1 requires the two to differ by at most 3 points on at least 200 grasps.
Runs are resumable: the same command continues an interrupted run.
"""

import argparse
from pathlib import Path

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.metrics import NULL_REASONS, format_rates
from diagrams.station.config import resolve_station_yaml


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--objects", type=int, default=25)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--out", type=Path, default=Path("runs/timestep"))
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    rates = {}
    for time_step in (0.002, 0.001):
        settings = EvalSettings("heuristic", "seen", args.objects, args.grasps, 64, disturbance=False,
                                station_config=resolve_station_yaml(time_step=time_step))
        summary = run_evaluation(settings, args.out / f"dt_{time_step * 1e3:g}ms", workers=args.workers)
        rates[time_step] = summary["sr"]
        print(f"time step {time_step * 1e3:g} ms: {format_rates(summary)}; reasons {summary['reasons']}")
        for source, by_source in summary["by_source"].items():
            print(f"{'':<20}{source:<20} {format_rates(by_source)}")
    if None in rates.values():
        print(f"SR(2 ms) - SR(1 ms) = n/a ({NULL_REASONS['sr']})")
    else:
        print(f"SR(2 ms) - SR(1 ms) = {100 * (rates[0.002] - rates[0.001]):+.1f} points (protocol bound: 3)")


if __name__ == "__main__":
    main()
