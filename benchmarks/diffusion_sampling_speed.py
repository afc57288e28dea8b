"""Prints the sampling speed of the shipped grasp diffusion models in grasps per second: K
anchors times M = `GRASPS_PER_ANCHOR` grasps per object in one batch, on seen objects: sampling alone, with the
penetration projection the methods apply (`diagrams.methods.diffusion.sample_candidates`), and
with the Where2Grasp scoring of the cloud too (the palm-anchored model needs it).

    python benchmarks/diffusion_sampling_speed.py [--anchors 8 64] [--objects 5] [--threads 2]

Each figure is the median over the objects after one warm-up, in eval mode, wall-clock.
"""

import argparse
import time

import numpy as np
import torch

from diagrams.methods.diffusion import GRASPS_PER_ANCHOR, PROJECTION, sample_candidates
from diagrams.methods.grasp_projection import cloud_projection
from hand_models import HandSpec
from learned.diffusion.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.where2grasp.model import Where2Grasp
from object_models import ObjectLibrary


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--anchors", type=int, nargs="+", default=[8, 64], help="K values to time")
    parser.add_argument("--objects", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    library = ObjectLibrary.default()
    assets = [library.load(i) for i in library.ids(split="seen")[: args.objects]]
    where2grasp = Where2Grasp.from_pretrained()
    hand = HandSpec.load()
    for name, directory in (("palm-diffusion", ANCHORED_WEIGHTS), ("diffusion-unanchored", UNANCHORED_WEIGHTS)):
        model = GraspDiffusion.from_pretrained(directory)
        for K in args.anchors:
            n = K * GRASPS_PER_ANCHOR
            sampling, projected, total = [], [], []
            for index, asset in enumerate([assets[0]] + assets):  # the first is a warm-up
                start = time.perf_counter()
                scores = where2grasp.predict(asset.points_O) if model.config.anchored else None
                scored = time.perf_counter()
                sample_candidates(model, asset.points_O, asset.normals_O, scores, n,
                                  torch.Generator().manual_seed(index))
                sampled = time.perf_counter()
                sample_candidates(model, asset.points_O, asset.normals_O, scores, n,
                                  torch.Generator().manual_seed(index),
                                  cloud_projection(hand, asset.points_O, asset.normals_O, PROJECTION))
                end = time.perf_counter()
                if index:
                    sampling.append(sampled - scored)
                    projected.append(end - sampled)
                    total.append(end - sampled + scored - start)
            rates = [f"{n / np.median(t):.0f} grasps/s {what} ({1e3 * np.median(t):.0f} ms)"
                     for what, t in (("sampling", sampling), ("sampling + projection", projected),
                                     ("with Where2Grasp scoring too", total))]
            print(f"{name}: K x M = {n} grasps per object: {', '.join(rates)}; {args.threads} threads, "
                  f"{model.config.sampling_steps} DDIM steps, w_cfg {model.config.w_cfg}, "
                  f"projection {PROJECTION.steps} steps")


if __name__ == "__main__":
    main()
