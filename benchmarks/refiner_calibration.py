"""How well the shipped refiners' critic ensembles are calibrated, and how often refinement
keeps the no-op, on stored corpus rows (no simulation: every row's signature is in the corpus).

    python benchmarks/refiner_calibration.py [--corpus runs/tactile/seen] [--unseen runs/tactile/unseen] [--bins 10]

For each shipped refiner (graph encoder, no tactile, MLP encoder): ROC AUC, expected
calibration error and the reliability table of the ensemble mean on the generator's grasps
of the held-out seen objects (the corpus objects the refiner was selected on, never trained
on) and of the unseen build; the share of those grasps on which `refine` keeps the unrefined
candidate (3 joint steps, then 3 pose steps, as the refined methods run it); and the share
held among each object's top ``--top`` grasps when ranked by the ensemble mean and by its
lower confidence bound mean - std (`diagrams.methods.refined.RANKING`), beside the share
held among all of them.
"""

import argparse

import numpy as np
import torch

from diagrams.methods.refined import load_refiner
from hand_models import HandSpec
from learned.classifier_metrics import expected_calibration_error, reliability, roc_auc
from learned.diffusion.grasp_diffusion import UNANCHORED_WEIGHTS, GraspDiffusion
from learned.provenance import check_held_out
from learned.refiner.model import REFINER_WEIGHTS, refine
from learned.refiner.rows import cloud_features, refiner_rows
from object_models import ObjectLibrary


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--corpus", nargs="+", default=["runs/tactile/seen"])
    parser.add_argument("--unseen", nargs="+", default=["runs/tactile/unseen"])
    parser.add_argument("--bins", type=int, default=10)
    parser.add_argument("--top", type=int, default=8, help="grasps kept per object when comparing rankings")
    args = parser.parse_args()
    torch.set_num_threads(1)
    hand, library = HandSpec.load(), ObjectLibrary.default()
    features = cloud_features(GraspDiffusion.from_pretrained(UNANCHORED_WEIGHTS), library)
    for weights in REFINER_WEIGHTS:
        refiner, encoder = load_refiner(weights)
        held_out = set(refiner.provenance.selected_on)
        sets = {"held-out seen": refiner_rows(args.corpus, encoder, features),
                "unseen": refiner_rows(args.unseen, encoder, features, splits=("unseen",))}
        check_held_out(sets["unseen"].object_ids, [refiner.provenance], "the unseen objects")
        print(f"\n{weights.name}:")
        for name, rows in sets.items():
            keep = rows.actor.clone()  # the generator's own grasps
            if name == "held-out seen":
                keep &= torch.tensor([rows.object_ids[int(i)] in held_out for i in rows.object_index])
            index = torch.nonzero(keep).flatten()
            q, z_t, cloud = rows.features(index)
            with torch.no_grad():  # the members' success probabilities (members, B); q_value is their mean
                members = torch.sigmoid(refiner.critic_logits(q, z_t, cloud))
            value = members.mean(0).numpy()
            y = rows.success[index].numpy()
            refined = refine(refiner, q, z_t, cloud, hand.lower, hand.upper)
            print(f"  {name}: {len(index)} grasps, {y.mean():.3f} held; AUC {roc_auc(value, y):.3f}, "
                  f"ECE {expected_calibration_error(value, y, args.bins):.3f}; no-op kept on "
                  f"{float(refined.refused.float().mean()):.3f}")
            table = ", ".join(f"{p:.2f}->{o:.2f} ({n})" for p, o, n in reliability(value, y, args.bins))
            print(f"    reliability (predicted -> observed (grasps)): {table}")
            by_score = {"mean": members.mean(0), "mean - std": members.mean(0) - members.std(0)}
            held = {ranking: top_held(score.numpy(), y, rows.object_index[index].numpy(), args.top)
                    for ranking, score in by_score.items()}
            print(f"    held among each object's top {args.top}: " + ", ".join(
                f"by {ranking} {shares[0]:.3f}" for ranking, shares in held.items())
                + f"; among all its grasps {held['mean'][1]:.3f} ({held['mean'][2]} objects)")


def top_held(score, held, object_index, top: int) -> tuple[float, float, int]:
    """Mean over objects with more than ``top`` grasps of the share held among the ``top``
    best by ``score``, the same among all of their grasps, and the number of such objects."""
    tops, alls = [], []
    for k in np.unique(object_index):
        rows = np.flatnonzero(object_index == k)
        if len(rows) > top:
            best = rows[np.argsort(-score[rows], kind="stable")[:top]]
            tops.append(held[best].mean())
            alls.append(held[rows].mean())
    return float(np.mean(tops)), float(np.mean(alls)), len(tops)


if __name__ == "__main__":
    main()
