"""Prints dataset build throughput in labelled grasps per core-hour, per generator.

    python benchmarks/dataset_throughput.py [--generators heuristic force-closure] [--objects 8]
        [--grasps-per-object 16] [--candidates 32] [--workers 2] [--out runs/dataset_throughput]

Each generator builds a small seen-split dataset from scratch (the output directory is
cleared first). Core time is this process's CPU time plus that of its finished worker
processes (getrusage of the children), so it counts generation, rollouts and writing.
"""

import argparse
import resource
import shutil
import time
from pathlib import Path

from diagrams.runs.dataset_build import BuildSettings, build_dataset


def _core_seconds() -> float:
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--generators", nargs="+", default=["heuristic", "force-closure"])
    parser.add_argument("--objects", type=int, default=8)
    parser.add_argument("--grasps-per-object", type=int, default=16)
    parser.add_argument("--candidates", type=int, default=32)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("runs/dataset_throughput"))
    args = parser.parse_args()
    for generator in args.generators:
        out = args.out / generator
        shutil.rmtree(out, ignore_errors=True)
        settings = BuildSettings(generator, "seen", args.objects, args.grasps_per_object,
                                 candidates=args.candidates, seed=args.seed)
        core0, wall0 = _core_seconds(), time.perf_counter()
        info = build_dataset(settings, out, workers=args.workers, progress=False)
        core, wall = _core_seconds() - core0, time.perf_counter() - wall0
        ratio = "-" if info["success_ratio"] is None else f"{info['success_ratio']:.3f}"
        print(f"{generator}: {info['grasps']} labelled grasps ({info['objects']} objects, success ratio "
              f"{ratio}) in {core:.0f} core-s ({wall:.0f} s wall, {args.workers} workers): "
              f"{info['grasps'] / (core / 3600):.0f} labelled grasps per core-hour")


if __name__ == "__main__":
    main()
