"""Tables I and II side by side: every method on the same held-out seen and unseen objects.

    python benchmarks/method_sr.py [--methods ...] [--objects 100] [--grasps 8] [--candidates 64]
        [--baselines palm-diffusion force-closure tactile-refined] [--robust-rows 3] [--splits seen unseen]
        [--out results/tables] [--workers N]

Per split and method: SR (95% CI) overall and per object source (procedural, random_urdfs,
ycb, which differ in difficulty and size), the fraction of executed grasps that held, the
reasons, penetration at q, the diversity of the executed grasps, the share of pre-checked
candidates that passed, core-seconds per object for proposing and for verifying (the
method's cost; executing its G grasps is the benchmark's), for a refined method its critic's
calibration on the executed grasps and how often the no-op was executed, and the paired SR
difference to each of ``--baselines``; then the seen-unseen gap of each method; then robust SR (the
six-direction disturbance test, `diagrams.runs.robustness`) of the ``--robust-rows`` methods
with the highest SR on unseen objects, on both splits.

Every method gets the same candidate budget and G grasps per object (protocol v1). The seen
objects are the first ``--objects`` of the frozen report holdout (`object_models.holdout`),
refused if any shipped weights trained or were selected on one; the unseen ones a seeded
choice of the unseen split. Resumable: the same command continues an interrupted run (each
method and split is its own run under ``--out``), so a table can be filled across sessions.
The per-grasp records behind the README's tables are committed in ``results/tables`` (the
default ``--out``): there this command reprints every finished run without simulating and
continues the unfinished ones.
"""

import argparse
from pathlib import Path

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import (
    cost_per_object,
    format_difference,
    format_precheck,
    format_rates,
    paired_difference,
)
from diagrams.runs.robustness import run_robustness
from learned.classifier_metrics import expected_calibration_error, reliability, roc_auc
from learned.shipped import shipped_holdout

METHODS = ("heuristic", "force-closure", "diffusion-unanchored", "palm-diffusion", "tactile-refined",
           "refined-no-tactile", "refined-mlp-encoder", "refined-unanchored", "force-closure-refined")


def _number(value, scale: float, digits: int) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def _summary_rows(split: str, method: str, summary: dict, records: list[dict]) -> list[str]:
    """The run's line, then one line per object source."""
    pen = summary["penetration_m"] or {}
    held = sum(r["success"] for r in records) / max(1, len(records))
    cost = cost_per_object(records)
    line = (f"{split:<7}{method:<22} {format_rates(summary)}, grasps held {100 * held:.1f}%; "
            f"core-s per object: proposing {_number(cost['proposing'], 1, 2)}, "
            f"verifying {_number(cost['verifying'], 1, 2)} (executing G: {_number(cost['executing'], 1, 1)}); "
            f"reasons {summary['reasons']}; object errors {summary['object_errors']}; penetration at q "
            f"median {_number(pen.get('median'), 1e3, 2)} p95 {_number(pen.get('p95'), 1e3, 2)} "
            f"max {_number(pen.get('max'), 1e3, 2)} mm; diversity: palm spread "
            f"{_number(summary['palm_spread_m'], 1e3, 1)} mm, "
            f"joint spread {_number(summary['joint_spread_rad'], 1, 3)} rad; "
            f"candidates passing the pre-check {format_precheck(summary)}")
    return [line] + [f"{'':<9}{source:<20} {format_rates(rates)}" for source, rates in summary["by_source"].items()]


def _difference_rows(method: str, baseline: str, records: list[dict], baseline_records: list[dict]) -> list[str]:
    paired = paired_difference(records, baseline_records)
    return ([f"{'':<7}{method} - {baseline}: {format_difference(paired)}"]
            + [f"{'':<9}{source:<20} {format_difference(block)}" for source, block in paired["by_source"].items()])


def _critic_rows(split: str, method: str, records: list[dict]) -> list[str]:
    """For a refined method (records with the critic's ``critic_mean``): the critic's ROC AUC,
    ECE and reliability on the executed grasps against their outcome, and how often the
    executed grasp is the no-op (the unrefined candidate)."""
    rated = [r for r in records if (r.get("method_detail") or {}).get("critic_mean") is not None]
    if not rated:
        return []
    mean = [r["method_detail"]["critic_mean"] for r in rated]
    held = [r["success"] for r in rated]
    no_op = sum(r["method_detail"]["refined"] == 0 for r in rated) / len(rated)
    table = ", ".join(f"{p:.2f}->{f:.2f} ({n})" for p, f, n in reliability(mean, held))
    return [f"{'':<7}{method} critic on the {len(rated)} executed grasps it scored: ROC AUC {roc_auc(mean, held):.3f}, "
            f"ECE {expected_calibration_error(mean, held):.3f}, no-op executed {100 * no_op:.1f}%; "
            f"reliability (predicted->held (grasps)): {table}"]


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


def _robust_rows(methods: list[str], splits: list[str], count: int, summaries: dict, out: Path,
                 workers: int | None) -> list[str]:
    """Robust SR of the ``count`` methods with the highest SR on unseen objects (or on the one split run)."""
    ranking_split = "unseen" if "unseen" in splits else splits[0]
    best = sorted(methods, key=lambda m: -(summaries[ranking_split, m]["sr"] or 0.0))[:count]
    rows = [f"robust SR (six hold directions), the best {count} by SR on {ranking_split} objects:"]
    for method in best:
        for split in splits:
            robust = run_robustness(out / split / method, workers=workers)
            rows.append(f"{split:<7}{method:<22} {format_rates(robust)}; re-executed grasps that did not repeat "
                        f"their outcome: {robust['mismatches']}")
            rows += [f"{'':<9}{source:<20} {format_rates(rates)}" for source, rates in robust["by_source"].items()]
    return rows


def table_settings(method: str, split: str, objects: int = 100, grasps: int = 8, candidates: int = 64) -> EvalSettings:
    """A table run's settings: the seen split's objects are the first ``objects`` of the report
    holdout, the unseen split's a seeded choice; no disturbance test (robust SR comes after)."""
    seen_ids = shipped_holdout("report", objects) if split == "seen" else None
    return EvalSettings(method, split, objects, grasps, candidates, disturbance=False, object_ids=seen_ids)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--baselines", nargs="*", default=["palm-diffusion", "force-closure", "tactile-refined"],
                        help="methods every other one is compared with, object by object (the full pipeline: "
                             "Table II's ablation costs)")
    parser.add_argument("--robust-rows", type=int, default=3, help="how many of the best methods get robust SR")
    parser.add_argument("--splits", nargs="+", choices=["seen", "unseen"], default=["seen", "unseen"])
    parser.add_argument("--out", type=Path, default=Path("results/tables"))
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    missing = [b for b in args.baselines if b not in args.methods]
    if missing:
        parser.error(f"--baselines {' '.join(missing)}: not among --methods")
    rows, records, summaries = [], {}, {}
    for split in args.splits:
        for method in args.methods:
            out = args.out / split / method
            settings = table_settings(method, split, args.objects, args.grasps, args.candidates)
            summaries[split, method] = run_evaluation(settings, out, workers=args.workers)
            records[split, method] = read_jsonl(out / "grasps.jsonl")
        for method in args.methods:
            rows += _summary_rows(split, method, summaries[split, method], records[split, method])
            rows += _critic_rows(split, method, records[split, method])
            rows += [row for baseline in args.baselines if baseline != method
                     for row in _difference_rows(method, baseline, records[split, method], records[split, baseline])]
    if len(args.splits) == 2:
        rows += _gap_rows(args.methods, summaries)
    if args.robust_rows > 0:
        rows += _robust_rows(args.methods, args.splits, args.robust_rows, summaries, args.out, args.workers)
    print("\n".join(rows))


if __name__ == "__main__":
    main()
