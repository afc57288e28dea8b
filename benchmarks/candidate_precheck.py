"""Prints the share of a diffusion model's sampled candidates that pass the protocol's 5 mm
pre-check, with and without the penetration projection, overall and per object source, and
the sampling speed (candidates per core-second, projection included, pre-check excluded).

    python benchmarks/candidate_precheck.py [--weights DIR ...] [--objects report|selection|unseen]
        [--count 100] [--candidates 64] [--projection-steps 0 30] [--distance cloud winding sdf] [--seed 0]

Every (weights, projection steps, distance) combination samples the same objects with the same
seeds. ``--objects``: a frozen seen holdout set (`object_models.holdout`) or a seeded pick of
the unseen split. The pre-check is protocol v1 phase 1 on a geometry-only station (`PreCheck.of_object`).
"""

import argparse
import dataclasses
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

from diagrams.methods.diffusion import PROJECTION, sample_candidates
from diagrams.methods.grasp_projection import GraspProjection, cloud_projection
from diagrams.protocol.precheck import PreCheck, passes_penetration
from diagrams.runs.objects import object_rng
from diagrams.station.config import load_station_config
from hand_models import HandSpec
from learned.diffusion.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.where2grasp.model import Where2Grasp
from object_models import ObjectLibrary
from object_models.holdout import HOLDOUT_SETS, seen_holdout
from object_models.library import seeded_pick
from object_models.sdf_torch import TorchSdf


def _object_ids(library: ObjectLibrary, which: str, count: int, seed: int) -> list[str]:
    if which in HOLDOUT_SETS:
        return list(seen_holdout(which))[:count]
    return seeded_pick(library.ids(split="unseen"), count, seed)


def _projection(hand, asset, distance: str, config) -> GraspProjection | None:
    """No projection ("none"), or one with the cloud proxy (signed by the tangent plane, "cloud",
    as the sampler projects, or by the winding number, "winding": `WindingDistance`) or the
    object's SDF grid."""
    if distance == "none":
        return None
    if distance in ("cloud", "winding"):
        return cloud_projection(hand, asset.points_O, asset.normals_O, config, winding=distance == "winding")
    points = torch.as_tensor(asset.points_O, dtype=torch.float32)
    return GraspProjection(hand, points, TorchSdf.from_grid(asset.sdf, name=asset.id), config)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--weights", nargs="+", type=Path, default=[ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS])
    parser.add_argument("--objects", choices=[*HOLDOUT_SETS, "unseen"], default="report")
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--projection-steps", nargs="+", type=int, default=[0, PROJECTION.steps])
    parser.add_argument("--distance", nargs="+", choices=["cloud", "winding", "sdf"], default=["cloud"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    where2grasp = Where2Grasp.from_pretrained()
    ids = _object_ids(library, args.objects, args.count, args.seed)
    assets = [library.load(i) for i in ids]
    probes = [PreCheck.of_object(hand, asset, config) for asset in assets]
    scores = [where2grasp.predict(asset.points_O) for asset in assets]
    print(f"{len(ids)} objects ({args.objects}), {args.candidates} candidates each; pass: pre-check depth <= "
          f"{1e3 * config.protocol.max_penetration:.0f} mm and joints within limits")
    for weights in args.weights:
        model = GraspDiffusion.from_pretrained(weights)
        for steps in args.projection_steps:
            for distance in (args.distance if steps else ["none"]):
                passed, by_source, core = 0, defaultdict(lambda: [0, 0]), 0.0
                for asset, probe, s in zip(assets, probes, scores):
                    generator = torch.Generator().manual_seed(int(object_rng(args.seed, asset.id).integers(2**63 - 1)))
                    t0 = time.process_time()
                    projection = _projection(hand, asset, distance, dataclasses.replace(PROJECTION, steps=steps))
                    candidates = sample_candidates(model, asset.points_O, asset.normals_O,
                                                   s if model.config.anchored else None, args.candidates, generator,
                                                   projection)
                    core += time.process_time() - t0
                    depth = probe.depths(candidates.q)
                    ok = int(np.sum(passes_penetration(depth, config.protocol)))  # NaN (joints outside limits) fails
                    passed += ok
                    row = by_source[library.info(asset.id).source]
                    row[0] += ok
                    row[1] += len(depth)
                total = len(assets) * args.candidates
                sources = ", ".join(f"{k} {100 * v[0] / v[1]:.1f}%" for k, v in sorted(by_source.items()))
                print(f"{weights.name:<22} projection {steps:>3} steps ({distance:<7}): "
                      f"pass {100 * passed / total:.1f}% ({sources}); {total / core:.1f} candidates per core-s")


if __name__ == "__main__":
    main()
