"""The physical check of Where2Grasp: heuristic grasps placed at the top-decile anchors of the
predicted field versus at its bottom-decile anchors, on held-out objects, executed under
settle-close-hold (the paper's best-versus-worst anchor gap, Fig. 2).

    python benchmarks/anchor_gap.py [--objects 50] [--grasps 8] [--weights DIR] [--workers N]
        [--split heldout-seen|unseen]

Objects (`learned.provenance.evaluation_ids`, seed 0): seen objects the weights' provenance never
trained or selected on, or with --split unseen the final report of the shipped weights only.
"""

import argparse
import os

import numpy as np

from diagrams.methods.registry import make_method
from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.metrics import bootstrap_interval
from diagrams.runs.parallel import run_tasks
from diagrams.runs.propose import grasp_request
from hand_models import HandSpec
from learned.provenance import evaluation_ids
from learned.where2grasp.model import DEFAULT_WEIGHTS, Where2Grasp
from object_models import ObjectLibrary

DECILE = 0.1


def _object_rates(task):
    object_id, grasps, weights = task
    library, hand = ObjectLibrary.default(), HandSpec.load()
    asset = library.load(object_id)
    scores = Where2Grasp.from_pretrained(weights).predict(asset.points_O)
    order = np.argsort(-scores)
    count = max(1, int(round(DECILE * len(order))))
    heuristic, runner = make_method("heuristic"), RolloutRunner(hand, asset)
    rates = []
    for anchors in (order[:count], order[-count:]):
        request = grasp_request(heuristic, asset, hand, runner.config, 64, grasps, seed=0)
        ranked = heuristic.propose_at(request, anchors)
        rates.append(np.mean([runner.run(q).outcome.success for q in ranked.q]))
    return object_id, rates


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--objects", type=int, default=50)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--weights", default=str(DEFAULT_WEIGHTS))
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--split", choices=["heldout-seen", "unseen"], default="heldout-seen")
    args = parser.parse_args()
    model = Where2Grasp.from_pretrained(args.weights)
    object_ids = evaluation_ids(ObjectLibrary.default(), args.split, [model], [DEFAULT_WEIGHTS], args.objects, seed=0)
    tasks = [(object_id, args.grasps, args.weights) for object_id in object_ids]
    results = dict(run_tasks(_object_rates, tasks, args.workers))
    rates = np.array([results[object_id] for object_id in object_ids])
    top, bottom = rates[:, 0], rates[:, 1]
    for name, values in (("top-decile anchors", top), ("bottom-decile anchors", bottom)):
        low, high = bootstrap_interval(values)
        print(f"{name}: SR {100 * values.mean():.1f}% (95% CI {100 * low:.1f}-{100 * high:.1f})")
    gap = top - bottom
    low, high = bootstrap_interval(gap)
    print(f"top - bottom: {100 * gap.mean():+.1f} points (95% CI {100 * low:+.1f} to {100 * high:+.1f}), "
          f"median per object {100 * np.median(gap):+.1f}, on {len(object_ids)} {args.split} objects x "
          f"{args.grasps} grasps per decile")


if __name__ == "__main__":
    main()
