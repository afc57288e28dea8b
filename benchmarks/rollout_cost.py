"""Prints core-seconds per settle-close-hold rollout and the real-time factor.

    python benchmarks/rollout_cost.py [--objects 6] [--grasps 8]

Heuristic grasps on seen-split objects, in this one process (one core), without the
disturbance test; pre-check failures are not simulated and not counted.
"""

import argparse
import time

import numpy as np

from diagrams.runs.metrics import PRECHECK_REASONS
from diagrams.runs.objects import select_objects
from diagrams.runs.propose import propose_grasps
from diagrams.runs.rollout import RolloutRunner
from diagrams.station.config import load_station_config
from hand_models import HandSpec
from object_models import ObjectLibrary


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--objects", type=int, default=6)
    parser.add_argument("--grasps", type=int, default=8)
    args = parser.parse_args()
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    cpu, wall, sim = [], [], []
    for object_id in select_objects(library, "seen", args.objects, seed=0):
        asset = library.load(object_id)
        ranked, _ = propose_grasps("heuristic", asset, hand, config, 64, args.grasps, 0)
        build = time.process_time()
        runner = RolloutRunner(hand, asset, config)
        build = time.process_time() - build
        for q in ranked.q:
            result = runner.run(q)
            if result.outcome.reason in PRECHECK_REASONS:
                continue
            cpu.append(result.cpu_s)
            wall.append(result.wall_s)
            sim.append(runner.context.get_time())
        print(f"{object_id:<32} station build {build:.3f} core-s")
    cpu, wall, sim = map(np.asarray, (cpu, wall, sim))
    print(f"rollouts simulated: {len(cpu)}")
    print(f"core-seconds per rollout: mean {cpu.mean():.3f}, median {np.median(cpu):.3f}, max {cpu.max():.3f}")
    print(f"simulated seconds per rollout: mean {sim.mean():.2f}")
    print(f"real-time factor (simulated / wall seconds): {sim.sum() / wall.sum():.2f}")


if __name__ == "__main__":
    main()
