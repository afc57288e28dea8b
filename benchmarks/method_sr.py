"""Prints SR (95% CI), robust SR, the fraction of executed grasps that held, penetration at q,
the reasons and the diversity of the executed grasps, for several methods on the same seen and unseen objects, and each method's
paired SR difference to the first one; each with a row per object source (procedural,
random_urdfs, ycb, a user's), since the sources differ in difficulty and size.

    python benchmarks/method_sr.py --methods heuristic force-closure [--objects 50] [--grasps 8]
        [--candidates 64] [--no-disturbance] [--out runs/method_sr]

Every method gets the same candidate budget and G grasps per object (protocol v1). The
objects of a split are the same for every method (a seeded choice). Resumable: the same
command continues an interrupted run.
"""

import argparse
import json
from pathlib import Path

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.metrics import format_difference, format_rates, paired_difference


def _number(value, scale: float, digits: int) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def _summary_rows(split: str, method: str, summary: dict, held: float) -> list[str]:
    """The run's line, then one line per object source."""
    pen = summary["penetration_m"] or {}
    line = (f"{split:<7}{method:<22} {format_rates(summary)}, grasps held {100 * held:.1f}%; penetration at q "
            f"median {_number(pen.get('median'), 1e3, 2)} p95 {_number(pen.get('p95'), 1e3, 2)} "
            f"max {_number(pen.get('max'), 1e3, 2)} mm; reasons {summary['reasons']}; "
            f"object errors {summary['object_errors']}; diversity: palm spread "
            f"{_number(summary['palm_spread_m'], 1e3, 1)} mm, joint spread {_number(summary['joint_spread_rad'], 1, 3)} "
            f"rad; {_number(summary['core_seconds_per_rollout'], 1, 2)} core-s per rollout")
    return [line] + [f"{'':<9}{source:<20} {format_rates(rates)}" for source, rates in summary["by_source"].items()]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=["heuristic", "force-closure"])
    parser.add_argument("--objects", type=int, default=50)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--no-disturbance", action="store_true")
    parser.add_argument("--out", type=Path, default=Path("runs/method_sr"))
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    rows, records = [], {}
    for split in ("seen", "unseen"):
        for method in args.methods:
            out = args.out / split / method
            settings = EvalSettings(method, split, args.objects, args.grasps, args.candidates,
                                    disturbance=not args.no_disturbance)
            summary = run_evaluation(settings, out, workers=args.workers)
            records[split, method] = [json.loads(line) for line in (out / "grasps.jsonl").read_text().splitlines()]
            held = sum(r["success"] for r in records[split, method]) / max(1, len(records[split, method]))
            rows += _summary_rows(split, method, summary, held)
            if method != args.methods[0]:
                paired = paired_difference(records[split, method], records[split, args.methods[0]])
                rows.append(f"{'':<7}{method} - {args.methods[0]}: {format_difference(paired)}")
                rows += [f"{'':<9}{source:<20} {format_difference(by_source)}"
                         for source, by_source in paired["by_source"].items()]
    print("\n".join(rows))


if __name__ == "__main__":
    main()
