"""Prints the Spearman rank correlation between Where2Grasp's predicted scores and the analytic
target s* on held-out objects, on full clouds and on partial clouds from random viewpoints.

    python benchmarks/where2grasp_rank.py [--weights learned/weights/where2grasp] [--objects 40]
        [--split heldout-seen|unseen] [--views 3] [--seed 0] [--out runs/where2grasp_rank.json]

Objects (`learned.provenance.evaluation_ids`): --objects of a seeded shuffle of the seen ids the
weights' provenance never trained or selected on (for comparing weights), or with --split unseen
of the unseen ids: the final report of the shipped weights, refused for any other --weights.
Spearman is per object over the points in the
target's mask M (a partial cloud: over its distinct visible points), then averaged. The
baseline ranks points by their distance to the observed cloud's centroid (nearer = better).
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr
from tqdm import tqdm

from learned.points.augment import partial_view
from learned.provenance import evaluation_ids
from learned.where2grasp.model import DEFAULT_WEIGHTS, Where2Grasp
from learned.where2grasp.target import HandGeometry, asset_target
from object_models import ObjectError, ObjectLibrary


def rho(a, b) -> float:
    return float(spearmanr(a, b).statistic) if np.ptp(a) > 0 and np.ptp(b) > 0 else float("nan")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--objects", type=int, default=40)
    parser.add_argument("--split", choices=["heldout-seen", "unseen"], default="heldout-seen")
    parser.add_argument("--views", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    library = ObjectLibrary.default()
    model = Where2Grasp.from_pretrained(args.weights)
    ids = evaluation_ids(library, args.split, [model], [DEFAULT_WEIGHTS], args.objects, args.seed)
    hand = HandGeometry.from_hand()
    rows, errors, t0 = [], {}, time.time()
    for object_id in tqdm(ids, desc="objects", unit="obj"):
        try:
            asset = library.load(object_id)
        except ObjectError as e:
            errors[object_id] = str(e)
            continue
        target, mask = asset_target(asset, hand)
        p = asset.points_O
        s = model.predict(p)
        row = {"id": object_id, "category": asset.category, "full": rho(s[mask], target[mask]),
               "full_baseline": rho(-np.linalg.norm(p - p.mean(0), axis=1)[mask], target[mask]),
               "partial": [], "partial_baseline": [], "visible_fraction": []}
        rng = np.random.default_rng([args.seed, len(rows)])
        for _ in range(args.views):
            index = partial_view(p, asset.normals_O, rng)
            sp = model.predict(p[index])
            first = np.unique(index, return_index=True)[1]  # one entry per distinct point
            keep = first[mask[index[first]]]
            q = p[index]
            row["partial"].append(rho(sp[keep], target[index[keep]]))
            row["partial_baseline"].append(rho(-np.linalg.norm(q - q.mean(0), axis=1)[keep], target[index[keep]]))
            row["visible_fraction"].append(len(first) / len(p))
        rows.append(row)
    seconds = time.time() - t0

    def stats(values):
        v = np.array([x for x in values if np.isfinite(x)])
        return f"mean {v.mean():+.3f}  median {np.median(v):+.3f}  (n={len(v)})" if len(v) else "n/a"

    print(f"Where2Grasp '{args.weights}' on {len(rows)} {args.split} objects ({len(errors)} failed to load), "
          f"{args.views} partial views each, {seconds:.0f} s")
    print(f"  full clouds     Spearman {stats([r['full'] for r in rows])}")
    print(f"  partial clouds  Spearman {stats([x for r in rows for x in r['partial']])}  "
          f"(visible {np.mean([x for r in rows for x in r['visible_fraction']]):.0%} of the points)")
    print(f"  baseline (centroid distance): full {stats([r['full_baseline'] for r in rows])}; "
          f"partial {stats([x for r in rows for x in r['partial_baseline']])}")
    for category in sorted({r["category"] for r in rows}):
        sub = [r for r in rows if r["category"] == category]
        print(f"  {category:28s} n={len(sub):2d}  full {np.nanmean([r['full'] for r in sub]):+.3f}  "
              f"partial {np.nanmean([x for r in sub for x in r['partial']]):+.3f}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"rows": rows, "errors": errors}, indent=1))


if __name__ == "__main__":
    main()
