"""Prints what a camera view costs and what its free space adds to planning, per object: the
render + cloud (crop, Drake normals, farthest-point sampling, the depth view), the free-space test
alone (`FreeSpace.occupied_depth` at the capsule spheres and box probes of the candidate budget),
the pre-check stand-in of those candidates without and with the learned view completion
(`CloudPreCheck`: building it, the completion's encoding of the cloud, the depths), the cloud
the completion completes (`completed_cloud`), and palm-diffusion's proposal from the view's cloud
without the view, with it planning on the seen cloud, and with it planning on the completed cloud
as shipped (core-s; without is the cloud-only path as it was before the free space).

    python benchmarks/view_cost.py [--objects 10] [--candidates 64] [--seed 0]

Objects: the first of the seeded unseen choice of `benchmarks/partial_view_sr.py`, one view each
from its first seeded tabletop direction. One process, one torch thread, the models loaded
before timing: run it on a quiet machine.
"""

import argparse
import time

import numpy as np
import torch

from diagrams.methods.completed_cloud import completed_cloud
from diagrams.methods.force_closure.hand_geometry import HandGeometry
from diagrams.methods.grasp_projection import COMPLETION_ALLOWANCE, CloudPreCheck
from diagrams.methods.registry import make_method
from diagrams.runs.cloud_grasps import grasps_from_cloud
from diagrams.runs.objects import benchmark_objects, object_rng, worker_context
from diagrams.station.cameras import CAMERA_STATION, VIEW_CROP_RADIUS, VIEW_DISTANCE, capture_views, tabletop_directions
from diagrams.station.config import ProtocolConfig, load_station_config
from diagrams.station.station import MakeGraspStation
from hand_models import HandKinematics, grasp_to_transform
from learned.points.free_space import FreeSpace
from learned.threads import torch_threads


def _cpu(work):
    start = time.process_time()
    result = work()
    return result, time.process_time() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=10)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    library, hand = worker_context()
    camera_config = load_station_config(CAMERA_STATION)
    geometry, kinematics = HandGeometry(hand, dtype=torch.float64), HandKinematics(hand, dtype=torch.float64)
    rows = []
    with torch_threads(1):
        for object_id in benchmark_objects("unseen", args.objects, args.seed):
            asset = library.load(object_id)
            station = MakeGraspStation(camera_config, hand, asset, tactile=False)
            context = station.CreateDefaultContext()
            direction = tabletop_directions(object_rng(args.seed, object_id), 2)[:1]
            view, view_s = _cpu(lambda: capture_views(station, context, camera_config.cameras, direction, VIEW_DISTANCE,
                                                      VIEW_CROP_RADIUS))
            if not rows:  # load the models before timing
                grasps_from_cloud("palm-diffusion", view.points_O, view.normals_O, hand, 8, 8, args.seed, object_id,
                                  views=view.views)
            seen_only = make_method("palm-diffusion")
            seen_only.complete_views = False
            plans = {}
            for name, method, views in (("without", "palm-diffusion", ()), ("seen", seen_only, view.views),
                                        ("with", "palm-diffusion", view.views)):
                plans[name] = _cpu(lambda: grasps_from_cloud(method, view.points_O, view.normals_O, hand,
                                                             args.candidates, args.candidates, args.seed, object_id,
                                                             views=views))
            _, completion_s = _cpu(lambda: completed_cloud(view.points_O, view.normals_O, view.views))
            q = torch.as_tensor(plans["with"][0].q)
            X_OH, theta = grasp_to_transform(q)
            X_OL = kinematics.link_poses(X_OH, theta)
            space = FreeSpace(view.views, torch.float64)
            _, test_s = _cpu(lambda: (space.occupied_depth(geometry.sphere_centres(X_OL), geometry.sphere_radius),
                                      space.occupied_depth(geometry.box_probe_points(X_OL))))
            stand_in_s = [_cpu(lambda: CloudPreCheck.of_cloud(hand, view.points_O, view.normals_O, ProtocolConfig(),
                                                             view.views, allowance).depths(q.numpy()))[1]
                          for allowance in (None, COMPLETION_ALLOWANCE)]
            rows.append((view_s, test_s, *stand_in_s, completion_s, plans["without"][1], plans["seen"][1],
                         plans["with"][1]))
            print(f"{object_id:<28} view {view_s:.3f} s, free-space test {1e3 * test_s:.1f} ms, stand-in without / "
                  f"with the completion {1e3 * stand_in_s[0]:.0f} / {1e3 * stand_in_s[1]:.0f} ms, completed cloud "
                  f"{completion_s:.2f} core-s, plan without the view / on the seen cloud / on the completed cloud "
                  f"{plans['without'][1]:.2f} / {plans['seen'][1]:.2f} / {plans['with'][1]:.2f} core-s", flush=True)
    median = np.median(np.array(rows), axis=0)
    print(f"median over {len(rows)} objects: view (render, cloud, normals, depth view) {median[0]:.3f} core-s; "
          f"free-space test of {args.candidates} candidates {1e3 * median[1]:.1f} ms; their stand-in "
          f"{1e3 * median[2]:.0f} ms without the completion, {1e3 * median[3]:.0f} ms with it; the completed cloud "
          f"{median[4]:.2f} core-s; palm-diffusion's proposal {median[5]:.2f} core-s without the view, "
          f"{median[6]:.2f} with it on the seen cloud, {median[7]:.2f} on the completed cloud")


if __name__ == "__main__":
    main()
