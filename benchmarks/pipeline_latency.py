"""Prints the end-to-end latency of the full pipeline on this machine, from an object's point
cloud to the grasp it executes, split by stage: the anchor field (Where2Grasp), sampling (the
palm-anchored diffusion model and the projection), the ranking pre-check, verification
(settle-close of every candidate in the station's verification mode, to read its tactile
signature), refinement (embedding, the actor-critic refiner, the refined grasps' pre-check and
the ensemble's ranking) and selection.

    python benchmarks/pipeline_latency.py [--objects 5] [--candidates 64] [--grasps 8] [--threads 1]

It runs the pipeline diagram (`diagrams.pipeline.diagram.MakeGraspPipeline` with a `GraspRefiner` in
its refiner slot) on the first unseen objects of the seeded selection, reading each stage's
output port in turn (each system's output is cached, so a port's time is its own stage's),
after one warm-up object; wall-clock seconds, median and mean over the objects. Building a
station is set-up, not latency, and is not counted. Run it on an otherwise idle machine.
"""

import argparse
import time

import numpy as np
import torch

from diagrams.methods.refined import REFINER_WEIGHTS
from diagrams.pipeline.diagram import MakeGraspPipeline
from diagrams.pipeline.grasp_refiner import GraspRefiner
from diagrams.protocol.verifier import GraspVerifier
from diagrams.runs.objects import select_objects
from diagrams.station.config import load_station_config
from diagrams.systems.point_cloud import make_point_cloud
from hand_models import HandSpec
from object_models import ObjectLibrary

STAGES = ("anchor field", "sampling", "ranking pre-check", "verification", "refinement", "selection")


def stage_times(asset, hand, config, candidates: int, grasps: int) -> dict[str, float]:
    """One object's wall seconds per stage, through a freshly built pipeline."""
    refiner = GraspRefiner(REFINER_WEIGHTS[0], GraspVerifier(hand, asset, config), hand, grasps)
    pipeline = MakeGraspPipeline(config, hand, asset, num_candidates=candidates, num_grasps=grasps, refiner=refiner)
    context = pipeline.CreateDefaultContext()
    pipeline.GetInputPort("object.cloud").FixValue(context, make_point_cloud(asset.points_O, asset.normals_O))
    times = {}
    for stage, port in (("anchor field", "object.anchor_scores"), ("sampling", "grasp.candidates"),
                        ("ranking pre-check", "grasp.ranked"), ("refined", "grasp.refined"),
                        ("selection", "grasp.q")):
        start = time.perf_counter()
        pipeline.GetOutputPort(port).Eval(context)
        times[stage] = time.perf_counter() - start
    refined = times.pop("refined")
    times["verification"] = refiner.stats.verify_s
    times["refinement"] = refined - refiner.stats.verify_s
    return times


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=5)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the evaluation's workers use 1)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    ids = select_objects(library, "unseen", args.objects + 1, seed=0)
    stage_times(library.load(ids[0]), hand, config, args.candidates, args.grasps)  # warm-up: models, caches
    rows = [stage_times(library.load(i), hand, config, args.candidates, args.grasps) for i in ids[1:]]
    print(f"pipeline latency, {args.objects} unseen objects, {args.candidates} candidates, G = {args.grasps}, "
          f"{args.threads} torch thread(s); wall-clock s, median / mean:")
    totals = [sum(row.values()) for row in rows]
    for stage in STAGES:
        values = [row[stage] for row in rows]
        print(f"  {stage:<18} {np.median(values):8.3f} / {np.mean(values):8.3f}"
              f"  ({100 * np.sum(values) / np.sum(totals):4.1f}% of the total)")
    print(f"  {'total':<18} {np.median(totals):8.3f} / {np.mean(totals):8.3f}")


if __name__ == "__main__":
    main()
