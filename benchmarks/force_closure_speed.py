"""Prints the force-closure optimiser's grasps per core-second on a few seen objects.

    python benchmarks/force_closure_speed.py [--objects 3] [--candidates 64] [--threads 1]
        [--iterations N] [--device cpu]

Core-seconds are process CPU time (time.process_time), so on a GPU they measure the host only.
"""

import argparse
import dataclasses
import time

import torch

from diagrams.methods.force_closure import ContactCandidates, ForceClosureConfig, optimize_grasps
from hand_models import HandKinematics, HandSpec, grasp_to_transform
from object_models import ObjectLibrary
from object_models.sdf_torch import TorchSdf


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=3, help="the first N seen objects, one per family")
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--iterations", type=int, default=None, help="default: the config's")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    config = ForceClosureConfig()
    if args.iterations is not None:
        config = dataclasses.replace(config, iterations=args.iterations)
    spec, library = HandSpec.load(), ObjectLibrary.default()
    families = {}
    for object_id in library.ids(split="seen"):
        families.setdefault(object_id.rsplit("_", 1)[0], object_id)
    candidates = ContactCandidates.from_hand(spec, config.palm_contact_grid, config.phalanx_contact_grid,
                                             device=args.device)
    total_grasps, total_cpu = 0, 0.0
    for object_id in list(families.values())[: args.objects]:
        asset = library.load(object_id)
        sdf = TorchSdf.from_grid(asset.sdf, device=args.device, name=object_id)
        cpu0, wall0 = time.process_time(), time.perf_counter()
        result = optimize_grasps(spec, sdf, asset.points_O, asset.normals_O, args.candidates,
                                 torch.Generator().manual_seed(args.seed), config)
        energy = result.energy.cpu()
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        total_grasps, total_cpu = total_grasps + args.candidates, total_cpu + cpu
        X_OH, theta = grasp_to_transform(result.q)
        X_OL = HandKinematics(spec, dtype=result.q.dtype, device=result.q.device).link_poses(X_OH, theta)
        phi = sdf.query(candidates.positions(X_OL, result.contact_index)).abs()
        terms = ", ".join(f"{t} {v.median().item():.3g}" for t, v in result.terms.items())
        print(f"{object_id}: {args.candidates} grasps in {cpu:.2f} core-s ({wall:.2f} s wall), "
              f"{args.candidates / cpu:.1f} grasps/core-s; "
              f"median |phi| at contacts {1e3 * phi.median().item():.1f} mm, "
              f"median energy {energy.median().item():.2f} ({terms})")
    print(f"force-closure optimiser: {total_grasps / total_cpu:.1f} grasps per core-second "
          f"({config.iterations} iterations, {args.candidates} candidates, {args.threads} thread(s), {args.device})")


if __name__ == "__main__":
    main()
