"""Prints tactile throughput: taxel queries per second of `tactile_from_poses` (one environment
and a batch), and the cost of one TactileSensor read as a ratio to one plant step.

    python benchmarks/tactile_throughput.py [--batch 64] [--repeats 300] [--steps 300] [--threads 1]

The grasp station of the default object is run from a power grasp through settle and into
closing (``--steps`` plant steps, each timed as ``simulator.AdvanceTo(t + time_step)``); the
tactile figures are taken at the hand pose reached, with the object's SDF grid. Each figure is
the mean over ``--repeats`` calls (a tenth of them for the batch), on the CPU in this process
and, where CUDA is present, on the GPU too. Torch uses ``--threads`` CPU threads (default 1:
one core, as a rollout worker process runs).
"""

import argparse
import time

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix

from diagrams.protocol.rollout import RolloutRunner
from diagrams.systems.skin_field import tactile_from_poses
from diagrams.systems.tactile_sensor import TactileSensor
from hand_models import HandSpec, rigid_transform_to_grasp
from hand_models.tactile_layout import TactileLayout
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary
from object_models.sdf_torch import TorchSdf


def mean_seconds(call, repeats: int, sync=lambda: None) -> float:
    call()
    sync()
    start = time.perf_counter()
    for _ in range(repeats):
        call()
    sync()
    return (time.perf_counter() - start) / repeats


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    hand, asset = HandSpec.load(), ObjectLibrary.default().load(DEFAULT_OBJECT_ID)
    layout = TactileLayout.from_hand(hand)

    # One plant step of the grasp station, from a power grasp across the palm.
    runner = RolloutRunner(hand, asset)
    (_, _, palm_size), = hand.collision_primitives()[hand.palm_link]
    radius = np.ptp(asset.trimesh().bounds[:, 0]) / 2
    X_HO = RigidTransform(RotationMatrix.MakeXRotation(-np.pi / 2), [0.03, 0.0, palm_size[2] / 2 + radius + 0.005])
    runner.precheck(rigid_transform_to_grasp(X_HO.inverse(), hand.open_pose))  # resets the station at q
    runner.simulator.Initialize()
    dt = runner.config.plant.time_step
    start = time.perf_counter()
    for _ in range(args.steps):
        runner.simulator.AdvanceTo(runner.context.get_time() + dt)
    step_s = (time.perf_counter() - start) / args.steps

    # One sensor read (the LeafSystem's output evaluation) at the state reached.
    hand_instance = runner.plant.GetModelInstanceByName("hand")
    indices = [runner.plant.GetBodyByName(name, hand_instance).index() for name in layout.link_names]
    sensor = TactileSensor(hand, layout, asset.sdf, indices, object_id=asset.id)
    X_WB = runner.diagram.GetOutputPort("body_poses").Eval(runner.context)
    X_WO = runner.diagram.GetOutputPort("object.pose").Eval(runner.context)
    context = sensor.CreateDefaultContext()
    sensor.GetInputPort("object.pose").FixValue(context, X_WO)
    poses = AbstractValue.Make(list(X_WB))
    fix = lambda: sensor.GetInputPort("body_poses").FixValue(context, poses)  # noqa: E731 (invalidates the cache)
    fix_s = mean_seconds(fix, args.repeats)
    read_s = mean_seconds(lambda: (fix(), sensor.GetOutputPort("hand.tactile").Eval(context)), args.repeats) - fix_s
    reading = sensor.GetOutputPort("hand.tactile").Eval(context)
    print(f"station: {asset.id}, {args.steps} plant steps of {dt * 1e3:.1f} ms from a power grasp "
          f"(t = {runner.context.get_time():.3f} s): {step_s * 1e3:.3f} ms per step")
    print(f"sensor read: {read_s * 1e3:.3f} ms ({layout.num_taxels} taxels, float64, cpu) = "
          f"{read_s / step_s:.3f} plant steps; reading: {(reading.pressure > 0).sum()} taxels pressed, "
          f"max {reading.pressure.max():.2f} N/cm^2")

    X_OW = X_WO.inverse()
    X_OL = np.stack([(X_OW @ X_WB[i]).GetAsMatrix4() for i in indices])
    rng = np.random.default_rng(0)
    X_OL_batch = np.repeat(X_OL[None], args.batch, axis=0)
    X_OL_batch[:, :, :3, 3] += rng.normal(0.0, 0.002, (args.batch, 1, 3))  # each environment a little apart
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for device in devices:
        sync = torch.cuda.synchronize if device == "cuda" else (lambda: None)
        for dtype in (torch.float32, torch.float64):
            sdf = TorchSdf.from_grid(asset.sdf, device=device, dtype=dtype, name=asset.id)
            for B, poses_O in ((1, X_OL[None]), (args.batch, X_OL_batch)):
                X = torch.tensor(poses_O, dtype=dtype, device=device)
                repeats = args.repeats if B == 1 else max(args.repeats // 10, 5)
                seconds = mean_seconds(lambda: tactile_from_poses(layout, sdf, X), repeats, sync)
                print(f"tactile_from_poses {device} {str(dtype)[6:]} B={B:3d}: {seconds * 1e3:8.3f} ms per call, "
                      f"{B * layout.num_taxels / seconds:12,.0f} taxel queries/s")


if __name__ == "__main__":
    main()
