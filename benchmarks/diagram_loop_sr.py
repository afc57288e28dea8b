"""The pipeline diagram's own verification loop on the simulated station: SR of its executed
grasp with the object restored between closes (the labelled simulation idealisation, under which
each close reads what `GraspVerifier` reads), without (the object stays where the last close
left it, floating with gravity off), and tracked (left where it is, re-observed by a camera
before every trial after the first and registered to the pipeline's cloud,
`diagrams.pipeline.object_tracking.TrackedPalm`), on the same objects and candidates.

    python benchmarks/diagram_loop_sr.py [--objects 30] [--verify 4] [--candidates 64] [--seed 0]
        [--cloud {full,one view,two views}] [--workers N] [--out runs/diagram_loop_sr]

Per object: ``MakeGraspPipeline(..., verify=k)`` from the object's cloud, run by
`RunVerifiedGrasp` with `SimulatedPalm` once per mode; the executed grasp (rank 0 of the refined
ranking, as ``palmgrasp pick`` executes) is judged under protocol v1. ``--cloud`` is what the
pipeline plans from: the whole surface, or the partial-view benchmarks' one or two seeded
tabletop views (`diagrams.runs.benchmark_clouds`, planned in the cloud frame K with the views'
free space). The tracking camera is that benchmark camera, fixed where it saw the object first
(the cloud's views; two for the whole surface); it renders the object where it now lies, the
hand out of its way (an arm would retract it). Printed: SR (95% CI) per mode, the paired
differences, the object's drift from where the cloud showed it at each trial (median, 90th
percentile), the tracking's surface error (the mean distance of the object's surface cloud at
the estimated pose to the same cloud at the true one, simulation truth for the figure only: zero
for a symmetric object's equivalent poses) and lost trials, and the core-s and simulated s per
object. Objects: the seeded choice of the unseen split ``palmgrasp eval`` makes. Resumable: an
object's records are written once all modes are done; one command per ``--out`` at a time.
"""

import argparse
import time
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from scipy.spatial import cKDTree

from diagrams.pipeline.diagram import MakeGraspPipeline
from diagrams.pipeline.object_tracking import TrackedPalm
from diagrams.pipeline.palm_placement import RunVerifiedGrasp, verification_end_time
from diagrams.runs.benchmark_clouds import CLOUDS, BenchmarkCamera, BenchmarkCloud, benchmark_clouds
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import format_difference, format_rates, paired_difference, summarize
from diagrams.runs.objects import object_rng, select_objects, worker_context
from diagrams.runs.resumable import resume_object_records
from diagrams.station.config import load_station_config
from diagrams.station.palm_mover import SimulatedPalm
from diagrams.systems.point_cloud import make_point_cloud
from learned.threads import torch_threads
from object_models import ObjectLibrary

RESTORED, LEFT, TRACKED = "restored (idealisation)", "left where it is", "tracked by a camera"
MODES = (RESTORED, LEFT, TRACKED)


def _palm(mode: str, pipeline, cloud: BenchmarkCloud, p_OK: np.ndarray, points_K: np.ndarray,
          camera: BenchmarkCamera) -> tuple[SimulatedPalm, object, list]:
    """(the simulated palm, the palm mover of ``mode`` around it, (the true X_VR, the camera's
    seconds) at each observation: filled by the tracked mode's camera). V is the cloud frame K
    of ``cloud`` (at ``p_OK``, the cloud there ``points_K``; O itself for the whole surface), R
    the frame on the object that was at K when the cloud was seen: the frame `TrackedPalm`
    estimates."""
    X_OK = RigidTransform(p_OK)
    simulated = SimulatedPalm(pipeline.GetSubsystemByName("station"), restore=mode == RESTORED,
                              X_VO0=X_OK.inverse())
    if mode != TRACKED:
        return simulated, simulated, []
    truth = []

    def observe(root_context) -> tuple[np.ndarray, np.ndarray]:
        X_KO = simulated.object_pose(root_context)  # the simulated camera renders the truth
        truth.append((X_KO @ X_OK, None))  # None: it saw too little
        seen = camera.see(len(cloud.views) or 2, X_OK @ X_KO)  # the object moved from where it was first seen, O
        truth[-1] = (truth[-1][0], seen.seconds)
        return seen.points_O - p_OK, seen.normals_O

    return simulated, TrackedPalm(simulated, observe, points_K, cloud.normals_O), truth


def _surface_error(points_R: np.ndarray, X_VR_true: RigidTransform, X_VR_estimated: np.ndarray) -> float:
    """The mean distance (m) of a cloud in R at the estimated pose of R to the same cloud at the true one."""
    X = X_VR_true.inverse().GetAsMatrix4() @ X_VR_estimated
    distance, _ = cKDTree(points_R).query(points_R @ X[:3, :3].T + X[:3, 3])
    return float(distance.mean())


def _object_records(task: tuple) -> tuple[str, list[dict], str | None]:
    """(id, one record per mode, error) of one object, in a worker."""
    object_id, verify, candidates, seed, cloud_name = task
    try:
        library, hand = worker_context()
        asset = library.load(object_id)
        config = load_station_config()
        torch_seed = int(object_rng(seed, object_id).integers(2**63 - 1))  # the seed palm-diffusion draws first
        pipeline = MakeGraspPipeline(config, hand, asset, num_candidates=candidates, num_grasps=8, seed=torch_seed,
                                     verify=verify)
        camera = BenchmarkCamera(asset, hand, seed)
        cloud = benchmark_clouds(asset, hand, seed, (cloud_name,))[cloud_name]
        p_OK, points_K, views_K = cloud.planning_frame()
        records = []
        for mode in MODES:
            cpu0 = time.process_time()
            simulator = Simulator(pipeline)
            context = simulator.get_mutable_context()
            pipeline.GetInputPort("object.cloud").FixValue(context, make_point_cloud(points_K, cloud.normals_O))
            pipeline.GetInputPort("object.views").FixValue(context, AbstractValue.Make(views_K))
            simulated, palm, truth = _palm(mode, pipeline, cloud, p_OK, points_K, camera)
            with torch_threads(1):
                run = RunVerifiedGrasp(simulator, pipeline, palm, verification_end_time(config, verify),
                                       config.protocol.control_period)
            executed = pipeline.GetOutputPort("palm.request").Eval(context)[1:]
            record = {"object_id": object_id, "source": asset.source, "category": asset.category,
                      "condition": mode, "cloud": cloud_name, "grasp_index": 0, "q": executed.tolist(),
                      "penetration": None, "success": run.outcome.success,
                      "reason": run.outcome.reason, "displacement": run.outcome.displacement,
                      "trials": run.trials, "sim_s": run.sim_s, "cpu_s": time.process_time() - cpu0,
                      "drift_m": [d.distance for d in simulated.drift], "drift_rad": [d.angle for d in simulated.drift]}
            if mode == TRACKED:
                tracks = palm.tracks[1:]
                points_R = asset.points_O - p_OK  # in R, the frame at K when the cloud was seen
                errors = [_surface_error(points_R, X, t.X_VO) for (X, _), t in zip(truth, tracks, strict=True)]
                record |= {"surface_error_m": errors, "lost": [t.lost for t in tracks],
                           "camera_s": [seconds for _, seconds in truth], "tracking_s": [t.seconds for t in tracks]}
            records.append(record)
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    return object_id, records, None


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=30)
    parser.add_argument("--verify", type=int, default=4)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cloud", choices=CLOUDS, default="full",
                        help="what the pipeline plans from: the whole surface, or the benchmark camera's views")
    parser.add_argument("--out", type=Path, default=Path("runs/diagram_loop_sr"))
    args = parser.parse_args()
    ids = select_objects(ObjectLibrary.default(), "unseen", args.objects, args.seed)
    settings = {k: v for k, v in vars(args).items() if k not in ("workers", "out", "objects")}
    start = time.perf_counter()
    task = (args.verify, args.candidates, args.seed, args.cloud)
    records = resume_object_records(_object_records, ids, task, args.out, settings, args.workers)
    objects = len({r["object_id"] for r in records})
    print(f"the diagram's loop, k = {args.verify} of {args.candidates}, from the {args.cloud} cloud, on {objects} "
          f"unseen objects ({time.perf_counter() - start:.0f} s this run; "
          f"{len(read_jsonl(args.out / 'errors.jsonl'))} object errors)")
    groups = {mode: [r for r in records if r["condition"] == mode] for mode in MODES}
    for mode, group in groups.items():
        if not group:
            continue
        drift = np.array([r["drift_m"] for r in group])
        summary = summarize(group, disturbance=False, seed=args.seed)
        print(f"{mode:<24} executed grasp {format_rates(summary)}; reasons {summary['reasons']}; core-s per object "
              f"{np.mean([r['cpu_s'] for r in group]):.1f}, simulated s {np.mean([r['sim_s'] for r in group]):.1f}")
        print(f"{'':<24} the object's drift at trials 2..{drift.shape[1]} (mm): median "
              f"{np.round(1e3 * np.median(drift[:, 1:], axis=0), 1).tolist()}, p90 "
              f"{np.round(1e3 * np.percentile(drift[:, 1:], 90, axis=0), 1).tolist()}")
        if mode == TRACKED:
            error = np.array([r["surface_error_m"] for r in group])
            lost = sum(reason is not None for r in group for reason in r["lost"])
            print(f"{'':<24} tracking surface error at trials 2..{drift.shape[1]} (mm): median "
                  f"{np.round(1e3 * np.median(error, axis=0), 1).tolist()}, p90 "
                  f"{np.round(1e3 * np.percentile(error, 90, axis=0), 1).tolist()}; {lost} of {error.size} lost; "
                  f"{np.mean([s for r in group for s in r['tracking_s']]):.2f} s per observation, of which the "
                  f"camera {np.mean([s for r in group for s in r['camera_s'] if s is not None]):.2f} s")
    for mode in (LEFT, TRACKED):
        print(f"{mode} minus {RESTORED}: {format_difference(paired_difference(groups[mode], groups[RESTORED]))}")
    print(f"{TRACKED} minus {LEFT}: {format_difference(paired_difference(groups[TRACKED], groups[LEFT]))}")


if __name__ == "__main__":
    main()
