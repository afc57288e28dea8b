"""Prints SR (95% CI), robust SR, the fraction of executed grasps that held, penetration at q,
the reasons, the diversity of the executed grasps and the share of pre-checked candidates that
passed, for several methods on the same held-out seen and unseen objects, each method's
paired SR difference to the first one and its seen-unseen gap; each with a row per object
source (procedural, random_urdfs, ycb), since the sources differ in difficulty and size.

    python benchmarks/method_sr.py --methods heuristic force-closure [--objects 100] [--grasps 8]
        [--candidates 64] [--no-disturbance] [--splits seen unseen] [--out runs/method_sr]

Every method gets the same candidate budget and G grasps per object (protocol v1). The seen
objects are the first ``--objects`` of the frozen report holdout (`object_models.holdout`),
refused if any shipped weights trained or were selected on one; the unseen ones a seeded
choice of the unseen split. Resumable: the same command continues an interrupted run, and a
run of one split is reused by a later command with both (the gap needs both).
"""

import argparse
import json
from pathlib import Path

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.metrics import format_difference, format_precheck, format_rates, paired_difference
from learned.shipped import shipped_holdout


def _number(value, scale: float, digits: int) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def _summary_rows(split: str, method: str, summary: dict, held: float) -> list[str]:
    """The run's line, then one line per object source."""
    pen = summary["penetration_m"] or {}
    line = (f"{split:<7}{method:<22} {format_rates(summary)}, grasps held {100 * held:.1f}%; penetration at q "
            f"median {_number(pen.get('median'), 1e3, 2)} p95 {_number(pen.get('p95'), 1e3, 2)} "
            f"max {_number(pen.get('max'), 1e3, 2)} mm; reasons {summary['reasons']}; "
            f"object errors {summary['object_errors']}; diversity: palm spread "
            f"{_number(summary['palm_spread_m'], 1e3, 1)} mm, "
            f"joint spread {_number(summary['joint_spread_rad'], 1, 3)} rad; "
            f"candidates passing the pre-check {format_precheck(summary)}; "
            f"{_number(summary['core_seconds_per_rollout'], 1, 2)} core-s per rollout")
    return [line] + [f"{'':<9}{source:<20} {format_rates(rates)}" for source, rates in summary["by_source"].items()]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=["heuristic", "force-closure"])
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--no-disturbance", action="store_true")
    parser.add_argument("--splits", nargs="+", choices=["seen", "unseen"], default=["seen", "unseen"])
    parser.add_argument("--out", type=Path, default=Path("runs/method_sr"))
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    rows, records, summaries = [], {}, {}
    seen_ids = shipped_holdout("report", args.objects)
    for split in args.splits:
        for method in args.methods:
            out = args.out / split / method
            settings = EvalSettings(method, split, args.objects, args.grasps, args.candidates,
                                    disturbance=not args.no_disturbance,
                                    object_ids=seen_ids if split == "seen" else None)
            summary = summaries[split, method] = run_evaluation(settings, out, workers=args.workers)
            records[split, method] = [json.loads(line) for line in (out / "grasps.jsonl").read_text().splitlines()]
            held = sum(r["success"] for r in records[split, method]) / max(1, len(records[split, method]))
            rows += _summary_rows(split, method, summary, held)
            if method != args.methods[0]:
                paired = paired_difference(records[split, method], records[split, args.methods[0]])
                rows.append(f"{'':<7}{method} - {args.methods[0]}: {format_difference(paired)}")
                rows += [f"{'':<9}{source:<20} {format_difference(by_source)}"
                         for source, by_source in paired["by_source"].items()]
    if len(args.splits) == 2:
        rows += _gap_rows(args.methods, summaries)
    print("\n".join(rows))


def _gap_rows(methods: list[str], summaries: dict) -> list[str]:
    """Per method, the seen-unseen gap overall and per source (SR on the report holdout minus SR on unseen objects)."""
    rows = ["seen-unseen gap (SR on held-out seen objects minus SR on unseen ones):"]
    for method in methods:
        seen, unseen = summaries["seen", method], summaries["unseen", method]
        sources = sorted(set(seen["by_source"]) & set(unseen["by_source"]))
        per_source = ", ".join(f"{source} {_gap(seen['by_source'][source], unseen['by_source'][source])}"
                               for source in sources)
        rows.append(f"{'':<7}{method:<22} {_gap(seen, unseen)} ({per_source})")
    return rows


def _gap(seen: dict, unseen: dict) -> str:
    if seen["sr"] is None or unseen["sr"] is None:
        return "n/a"
    return f"{100 * (seen['sr'] - unseen['sr']):+.1f} pts"


if __name__ == "__main__":
    main()
