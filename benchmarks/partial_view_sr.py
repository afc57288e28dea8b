"""Prints the SR of a method planning from a cloud alone, per cloud: the object's full surface
cloud, one simulated depth-camera view, and two fused views; overall and per object source,
with the camera's render + cloud time per view.

    python benchmarks/partial_view_sr.py [--method palm-diffusion] [--objects 100] [--grasps 8]
        [--candidates 64] [--seed 0] [--workers N] [--out runs/partial_view_sr]

Objects: the seeded choice of the unseen split that ``palmgrasp eval --split unseen`` and
`benchmarks/method_sr.py` take for the same seed. Views: the camera of
``diagrams/station/camera_station.yaml`` sees the object from a random direction on the sphere
around it (seeded per object; the second view adds a second direction), 0.5 m away; the cloud
is cropped, its normals estimated, 1024 points kept (`diagrams.station.cameras.capture_views`).
Every cloud goes through the cloud-only path (`diagrams.runs.cloud_grasps.grasps_from_cloud`:
the cloud frame K, no verifier, the cloud-based penetration stand-in), and the grasps are
executed on the true object under protocol v1 without the disturbance test. Resumable: an
object's records are written once all its conditions are done.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.cloud_grasps import grasps_from_cloud
from diagrams.runs.evaluation import method_error_record
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import format_rates, summarize
from diagrams.runs.objects import object_rng, select_objects, worker_context
from diagrams.runs.resumable import resume_object_records
from diagrams.station.cameras import capture_views
from diagrams.station.config import load_station_config
from diagrams.station.station import MakeGraspStation
from learned.points.augment import random_direction
from learned.threads import torch_threads
from object_models import ObjectLibrary

CAMERA_STATION = Path(__file__).parents[1] / "diagrams" / "station" / "camera_station.yaml"
CONDITIONS = ("full", "one view", "two views")
DISTANCE, CROP_RADIUS = 0.5, 0.25  # m


def _object_records(task: tuple) -> tuple[str, list[dict], str | None]:
    """(id, records of every condition with the seconds per view, error) of one object, in a worker."""
    object_id, method, grasps, candidates, seed = task
    try:
        library, hand = worker_context()
        asset = library.load(object_id)
        camera_config = load_station_config(CAMERA_STATION)
        station = MakeGraspStation(camera_config, hand, asset, tactile=False)
        context = station.CreateDefaultContext()
        rng = object_rng(seed, object_id)
        directions = np.stack([random_direction(rng), random_direction(rng)])
        with torch_threads(1):
            views = [capture_views(station, context, camera_config.cameras, directions[:k], DISTANCE, CROP_RADIUS)
                     for k in (1, 2)]
        runner = RolloutRunner(hand, asset, load_station_config())
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    clouds = {"full": (asset.points_O, asset.normals_O), "one view": (views[0].points_O, views[0].normals_O),
              "two views": (views[1].points_O, views[1].normals_O)}
    records = []
    for condition, (points, normals) in clouds.items():
        common = {"object_id": object_id, "source": asset.source, "category": asset.category,
                  "condition": condition, "cloud_points": len(points)}
        wall0, cpu0 = time.perf_counter(), time.process_time()
        try:
            ranked = grasps_from_cloud(method, points, normals, hand, candidates, grasps, seed, object_id)
        except ValueError as error:  # e.g. a degenerate cloud: G failed grasps
            failed = method_error_record(f"{type(error).__name__}: {error}", False, time.perf_counter() - wall0,
                                         time.process_time() - cpu0)
            records += [{**common, "grasp_index": i, **failed} for i in range(grasps)]
            continue
        records += [{**common, "grasp_index": i, **runner.run(q, disturbance=False).to_record()}
                    for i, q in enumerate(ranked.q)]
    seconds = [views[0].seconds, views[1].seconds / 2]
    return object_id, [{**r, "view_seconds": seconds} for r in records], None


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", default="palm-diffusion")
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/partial_view_sr"))
    args = parser.parse_args()
    settings = {k: v for k, v in vars(args).items() if k not in ("workers", "out")}
    ids = select_objects(ObjectLibrary.default(), "unseen", args.objects, args.seed)
    start = time.perf_counter()
    records = resume_object_records(_object_records, ids, (args.method, args.grasps, args.candidates, args.seed),
                                    args.out, settings, args.workers)
    print(f"{args.method} on {len({r['object_id'] for r in records})} unseen objects, G = {args.grasps} of "
          f"{args.candidates}, from a cloud alone ({time.perf_counter() - start:.0f} s this run; "
          f"{len(read_jsonl(args.out / 'errors.jsonl'))} object errors)")
    for condition in CONDITIONS:
        group = [r for r in records if r["condition"] == condition]
        summary = summarize(group, disturbance=False, seed=args.seed)
        print(f"{condition:<10} {format_rates(summary)}; reasons {summary['reasons']}")
        for source, rates in summary["by_source"].items():
            print(f"{'':<12}{source:<20} {format_rates(rates)}")
    per_view = np.array([r["view_seconds"] for r in records if r["grasp_index"] == 0 and r["condition"] == "full"])
    if len(per_view):
        print(f"camera render + cloud per view: median {np.median(per_view[:, 0]):.3f} s (one view), "
              f"{np.median(per_view[:, 1]):.3f} s (each of two)")


if __name__ == "__main__":
    main()
