"""Prints the end-to-end latency of the deployable pipeline on this machine, from an object's
point cloud to the grasp it executes, split by stage: the anchor field (Where2Grasp), sampling
(the palm-anchored diffusion model and the projection), the ranker (its pre-check stand-in from
the cloud, `CloudPreCheck`), the chooser (the stability proxy: the no-tactile critic picks the k
candidates to verify), verification (the hand settles and closes at each of the k, through the
closer and the station's ports, and its signature is read), refinement (embedding, the
actor-critic refiner, the refined grasps' pre-check, the ensemble's ranking) and execution (the
refined choice's settle and close, then, in simulation only, the protocol's hold and judge).

    python benchmarks/pipeline_latency.py [--objects 5] [--candidates 64] [--grasps 8] [--verify 4]
        [--restore | --no-restore] [--threads 1]

It runs the pipeline diagram (`diagrams.pipeline.diagram.MakeGraspPipeline` with ``verify`` = k,
the path of the ``tactile-refined-k*`` methods) under `RunVerifiedGrasp` with a `SimulatedPalm`
on the first unseen objects of the seeded selection, after one warm-up object. The first four
stages are read from their output ports in turn before simulating (each system's output is
cached and depends on the cloud only, so a port's time is its own stage's); verification is the
time from the first trial's placement to the execution's, less the refinement computed in
between (the refiner's `refine_split`, timed where the refiner calls it); execution is the rest
of the run. Each stage in wall-clock and core (process CPU) seconds, median / mean over the
objects; for verification and execution also the simulated seconds (the hand's: what a real
hand would spend closing). ``--restore`` (the default) puts the object back at its observed
pose before each close, a simulation idealisation (the object floats with gravity off; without
it, a close can push the object out of reach and later closes touch nothing, which changes the
simulation's cost). Building a station is set-up, not latency, and is not counted. Run it on an
otherwise idle machine, in one process.
"""

import argparse
import time

import numpy as np
import torch
from pydrake.systems.analysis import Simulator

import diagrams.pipeline.grasp_refiner as grasp_refiner
from diagrams.pipeline.diagram import MakeGraspPipeline
from diagrams.pipeline.palm_placement import RunVerifiedGrasp, verification_end_time
from diagrams.protocol.outcome import PENDING
from diagrams.runs.objects import select_objects
from diagrams.station.config import load_station_config
from diagrams.station.palm_mover import SimulatedPalm
from diagrams.systems.point_cloud import make_point_cloud
from hand_models import HandSpec
from object_models import ObjectLibrary

PORT_STAGES = (("anchor field", "object.anchor_scores"), ("sampling", "grasp.candidates"),
               ("ranker (cloud pre-check)", "grasp.ranked"), ("chooser (proxy)", "grasp.to_verify"))
STAGES = (*(stage for stage, _ in PORT_STAGES), "verification", "refinement", "execution")


def _clocks() -> np.ndarray:
    return np.array([time.perf_counter(), time.process_time()])


class _RefineClock:
    """Wraps the refiner's `refine_split` (the module global its system calls) to add up the
    wall and core seconds spent in it."""

    def __init__(self):
        self.inner, self.spent, self.calls = grasp_refiner.refine_split, np.zeros(2), 0

    def __call__(self, *args, **kwargs):
        start = _clocks()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.spent += _clocks() - start
            self.calls += 1


class _TimedPalm:
    """A palm mover noting the clocks and the simulated time at each placement."""

    def __init__(self, palm):
        self.palm, self.placed = palm, []

    def place(self, root_context, trial, q):
        self.placed.append((_clocks(), root_context.get_time()))
        return self.palm.place(root_context, trial, q)


def stage_times(asset, hand, config, candidates: int, grasps: int, verify: int,
                restore: bool) -> dict[str, np.ndarray]:
    """One object's [wall s, core s] per stage (and [sim s, NaN] for ``closing, simulated`` and
    ``execution, simulated``; ``outcome`` its id and outcome), through a freshly built pipeline."""
    pipeline = MakeGraspPipeline(config, hand, asset, num_candidates=candidates, num_grasps=grasps, verify=verify)
    simulator = Simulator(pipeline)
    context = simulator.get_mutable_context()
    pipeline.GetInputPort("object.cloud").FixValue(context, make_point_cloud(asset.points_O, asset.normals_O))
    times = {}
    for stage, port in PORT_STAGES:
        start = _clocks()
        pipeline.GetOutputPort(port).Eval(context)
        times[stage] = _clocks() - start
    clock, palm = _RefineClock(), _TimedPalm(SimulatedPalm(pipeline.GetSubsystemByName("station"), restore=restore))
    grasp_refiner.refine_split = clock
    try:
        run = RunVerifiedGrasp(simulator, pipeline, palm, verification_end_time(config, verify),
                               config.protocol.control_period)
        end = _clocks()
    finally:
        grasp_refiner.refine_split = clock.inner
    if run.trials != verify + 1 or run.outcome.reason == PENDING:
        raise RuntimeError(f"object '{asset.id}': the run ended after {run.trials} trials, outcome "
                           f"{run.outcome.reason} (simulated to {run.sim_s:.2f} s)")
    if clock.calls != 1:
        raise RuntimeError(f"object '{asset.id}': the refiner ran {clock.calls} times, expected once")
    (first, _), (executed, executed_sim) = palm.placed[0], palm.placed[-1]
    times["verification"] = executed - first - clock.spent
    times["refinement"] = clock.spent
    times["execution"] = end - executed
    signatures = pipeline.GetOutputPort("verification.signatures").Eval(context)
    times["closing, simulated"] = np.array([sum(s.closed_at for s in signatures), np.nan])
    times["execution, simulated"] = np.array([run.sim_s - executed_sim, np.nan])
    times["outcome"] = f"{asset.id}: {run.outcome.reason}"
    return times


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=5)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--verify", type=int, default=4, help="the verification budget k (closes before executing)")
    parser.add_argument("--restore", action=argparse.BooleanOptionalAction, default=True,
                        help="put the object back before each close (a simulation idealisation; default on)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the evaluation's workers use 1)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    ids = select_objects(library, "unseen", args.objects + 1, seed=0)
    run = (args.candidates, args.grasps, args.verify, args.restore)
    stage_times(library.load(ids[0]), hand, config, *run)  # warm-up: models, caches
    rows = [stage_times(library.load(i), hand, config, *run) for i in ids[1:]]
    mode = "restore=True (the object put back before each close: a simulation idealisation)" if args.restore \
        else "restore=False (the object left where each close put it)"
    print(f"pipeline latency, {args.objects} unseen objects, {args.candidates} candidates, k = {args.verify} "
          f"verified, G = {args.grasps}, {args.threads} torch thread(s), {mode}")
    print(f"outcomes (not a success rate): {', '.join(row['outcome'] for row in rows)}")
    print(f"  {'stage':<26} {'wall s, median / mean':>22} {'core s, median / mean':>22}  share of wall")
    totals = np.array([sum(row[stage] for stage in STAGES) for row in rows])
    for stage in STAGES:
        values = np.array([row[stage] for row in rows])
        print(f"  {stage:<26} {np.median(values[:, 0]):9.3f} / {np.mean(values[:, 0]):9.3f}"
              f"  {np.median(values[:, 1]):9.3f} / {np.mean(values[:, 1]):9.3f}"
              f"  {100 * values[:, 0].sum() / totals[:, 0].sum():5.1f}%")
    print(f"  {'total':<26} {np.median(totals[:, 0]):9.3f} / {np.mean(totals[:, 0]):9.3f}"
          f"  {np.median(totals[:, 1]):9.3f} / {np.mean(totals[:, 1]):9.3f}")
    for stage, what in (("closing, simulated", "the k settle-closes"),
                        ("execution, simulated", "settle, close and the simulation's hold")):
        values = np.array([row[stage][0] for row in rows])
        print(f"  {stage:<26} {np.median(values):9.3f} / {np.mean(values):9.3f}  simulated s: {what}")


if __name__ == "__main__":
    main()
