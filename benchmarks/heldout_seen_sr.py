"""Prints SR (95% CI), overall and per object source, diversity and the share of candidates
passing the pre-check, of methods on the selection holdout (`object_models.holdout`): the seen
objects models are chosen and tuned on, which no training corpus may hold (protocol v1: never
unseen categories).

    python benchmarks/heldout_seen_sr.py --methods palm-diffusion [--objects 39] [--out runs/heldout_seen_sr]

The objects are the first ``--objects`` of the selection holdout, refused if the shipped
weights trained on one; G = 8 of a budget of 64, without the disturbance test. Resumable.
"""

import argparse
from pathlib import Path

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.metrics import format_precheck, format_rates
from learned.shipped import shipped_holdout
from object_models.holdout import seen_holdout


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=["palm-diffusion"])
    parser.add_argument("--objects", type=int, default=len(seen_holdout("selection")))
    parser.add_argument("--out", type=Path, default=Path("runs/heldout_seen_sr"))
    args = parser.parse_args()
    chosen = shipped_holdout("selection", args.objects)
    for method in args.methods:
        settings = EvalSettings(method, "seen", len(chosen), 8, 64, disturbance=False, object_ids=chosen)
        s = run_evaluation(settings, args.out / method)
        spread = ("n/a" if s["palm_spread_m"] is None else
                  f"palm spread {1e3 * s['palm_spread_m']:.1f} mm, joint spread {s['joint_spread_rad']:.3f} rad")
        print(f"{method:<22} {format_rates(s)} (selection holdout); reasons {s['reasons']}; diversity {spread}; "
              f"candidates passing the pre-check {format_precheck(s)}")
        for source, rates in s["by_source"].items():
            print(f"{'':<24}{source:<20} {format_rates(rates)}")


if __name__ == "__main__":
    main()
