"""Prints SR (95% CI), robust SR, the fraction of executed grasps that held, penetration at q,
the reasons and the diversity of the executed grasps, for several methods on the same seen and unseen objects, and each method's
paired SR difference to the first one.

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
from diagrams.runs.metrics import paired_difference


def _percent(low_high) -> str:
    return f"{100 * low_high[0]:.1f}-{100 * low_high[1]:.1f}"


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
            pen = summary.get("penetration_m", {})
            robust = (f", robust SR {100 * summary['robust_sr']:.1f}% ({_percent(summary['robust_sr_ci95'])})"
                      if "robust_sr" in summary else "")
            rows.append(f"{split:<7}{method:<22} SR {100 * summary['sr']:5.1f}% ({_percent(summary['sr_ci95'])})"
                        f"{robust}, grasps held {100 * held:.1f}%, {summary['objects']} objects, "
                        f"{summary['grasps']} grasps; penetration at q median {1e3 * pen.get('median', float('nan')):.2f} "
                        f"p95 {1e3 * pen.get('p95', float('nan')):.2f} max {1e3 * pen.get('max', float('nan')):.2f} mm; "
                        f"reasons {summary['reasons']}; object errors {summary['object_errors']}; "
                        f"diversity: palm spread {1e3 * summary['palm_spread_m']:.1f} mm, joint spread "
                        f"{summary['joint_spread_rad']:.3f} rad; {summary['core_seconds_per_rollout']:.2f} core-s per rollout")
            if method != args.methods[0]:
                paired = paired_difference(records[split, method], records[split, args.methods[0]])
                rows.append(f"{'':<7}{method} - {args.methods[0]}: {100 * paired['difference']:+.1f} points "
                            f"(95% CI {100 * paired['ci95'][0]:+.1f} to {100 * paired['ci95'][1]:+.1f}) "
                            f"on {paired['objects']} shared objects")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
