"""Prints SR (95% CI), overall and per object source, and diversity of methods on seen-split
objects that no training corpus holds: the set for model selection, which must never use
unseen categories (protocol v1).

    python benchmarks/heldout_seen_sr.py --methods palm-diffusion [--objects 40]
        [--corpus runs/corpus/heuristic runs/corpus/force-closure] [--out runs/heldout_seen_sr]

The objects are a seeded choice among the seen objects without a shard in any ``--corpus``
directory; G = 8 of a budget of 64, without the disturbance test. Resumable.
"""

import argparse
from pathlib import Path


from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.metrics import format_rates
from learned.grasp_dataset import read_shards
from object_models import ObjectLibrary
from object_models.library import seeded_pick


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=["palm-diffusion"])
    parser.add_argument("--objects", type=int, default=40)
    parser.add_argument("--corpus", nargs="+", type=Path,
                        default=[Path("runs/corpus/heuristic"), Path("runs/corpus/force-closure")])
    parser.add_argument("--out", type=Path, default=Path("runs/heldout_seen_sr"))
    parser.add_argument("--seed", type=int, default=123)
    args = parser.parse_args()
    trained = {shard.attrs["object_id"] for shard in read_shards(args.corpus)}
    heldout = [i for i in ObjectLibrary.default().ids(split="seen") if i not in trained]
    if len(heldout) < args.objects:
        raise ValueError(f"--objects {args.objects}: only {len(heldout)} seen objects lie outside {args.corpus}")
    chosen = tuple(seeded_pick(heldout, args.objects, args.seed))
    for method in args.methods:
        settings = EvalSettings(method, "seen", len(chosen), 8, 64, disturbance=False, object_ids=chosen)
        s = run_evaluation(settings, args.out / method)
        spread = ("n/a" if s["palm_spread_m"] is None else
                  f"palm spread {1e3 * s['palm_spread_m']:.1f} mm, joint spread {s['joint_spread_rad']:.3f} rad")
        print(f"{method:<22} {format_rates(s)} (held-out seen objects); reasons {s['reasons']}; diversity {spread}")
        for source, rates in s["by_source"].items():
            print(f"{'':<24}{source:<20} {format_rates(rates)}")


if __name__ == "__main__":
    main()
