"""Prints the sampling speed of the shipped grasp diffusion models in grasps per second: K
anchors times M grasps per object in one batch, on seen objects, with and without the
Where2Grasp scoring of the cloud (the palm-anchored model needs it).

    python benchmarks/diffusion_sampling_speed.py [--anchors 8 64] [--per-anchor 8] [--objects 5] [--threads 2]

Each figure is the median over the objects after one warm-up, in eval mode, wall-clock.
"""

import argparse
import time

import numpy as np
import torch

from learned.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.where2grasp import Where2Grasp
from object_models import ObjectLibrary


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--anchors", type=int, nargs="+", default=[8, 64], help="K values to time")
    parser.add_argument("--per-anchor", type=int, default=8, help="M")
    parser.add_argument("--objects", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    library = ObjectLibrary.default()
    assets = [library.load(i) for i in library.ids(split="seen")[: args.objects]]
    where2grasp = Where2Grasp.from_pretrained()
    for name, directory in (("palm-diffusion", ANCHORED_WEIGHTS), ("diffusion-unanchored", UNANCHORED_WEIGHTS)):
        model = GraspDiffusion.from_pretrained(directory)
        for K in args.anchors:
            sampling, total = [], []
            for index, asset in enumerate([assets[0]] + assets):  # the first is a warm-up
                generator = torch.Generator().manual_seed(index)
                start = time.perf_counter()
                scores = where2grasp.predict(asset.points_O) if model.config.anchored else None
                scored = time.perf_counter()
                model.sample(asset.points_O, asset.normals_O, scores, K, args.per_anchor, generator)
                end = time.perf_counter()
                if index:
                    sampling.append(end - scored)
                    total.append(end - start)
            n = K * args.per_anchor
            print(f"{name}: K={K} x M={args.per_anchor} = {n} grasps per object: "
                  f"{n / np.median(sampling):.0f} grasps/s sampling ({1e3 * np.median(sampling):.0f} ms), "
                  f"{n / np.median(total):.0f} grasps/s with Where2Grasp scoring "
                  f"({1e3 * np.median(total):.0f} ms), {args.threads} threads, "
                  f"{model.config.sampling_steps} DDIM steps, w_cfg {model.config.w_cfg}")


if __name__ == "__main__":
    main()
