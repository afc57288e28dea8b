"""What the actor does to verified candidates, per test-time setting: choose its steps, step
scale and acceptance margin on the selection holdout (never on unseen or report objects).

    python benchmarks/actor_tuning.py [--objects 39] [--verify 16] [--candidates 64] [--seed 0]
        [--cloud full|"one view"|"two views"] [--variants 3,3,1,0 0,3,1,0 ...] [--workers N]
        [--out runs/actor_tuning]

Per object of the seen split's selection holdout: palm-diffusion proposes the candidate
budget from the whole surface cloud (or with ``--cloud`` from what one camera view or two fused
views show, planned in the cloud frame K with the cameras' depth views, as
`benchmarks/verify_budget_sr.py` plans), the stability proxy orders those that pass the cloud's
pre-check (`split_for_verification`), and the hand settles and closes at the best
``--verify`` (`GraspVerifier`, protocol phases 1-3, wherever it is told). Each verified
candidate is executed unmoved (protocol v1, no disturbance test), and each variant ``J,P,S,G``
refines all of them on their signatures (`learned.refiner.model.refine`: J joint steps, P pose
steps, step scale S, acceptance margin G on the ensemble mean critic; a refined grasp that fails
the cloud's pre-check falls back). Only the moved grasps are executed again. So every variant is paired
with the unmoved candidates by construction.

Printed per variant: the candidates moved, fixed (failed unmoved, held moved) and broken
(held unmoved, failed moved), the verified candidates' SR and its paired difference to the
unmoved ones (the actor's lift over every verified candidate), and the same for the proxy's
best candidate alone (k = 1's executed grasp). Resumable: an object's records are written
once all its variants are done; one command per ``--out`` at a time.
"""

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import torch

from diagrams.methods.budgeted import split_for_verification
from diagrams.methods.diffusion import shipped_model
from diagrams.methods.grasp_projection import CloudPreCheck
from diagrams.methods.refined import load_refiner, refine_passing, settle_close
from diagrams.methods.registry import make_method
from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.benchmark_clouds import CLOUDS, benchmark_clouds
from diagrams.runs.cloud_grasps import VerifierInCloudFrame
from diagrams.runs.metrics import format_difference, format_rates, paired_difference, summarize
from diagrams.runs.objects import worker_context
from diagrams.runs.propose import grasp_request
from diagrams.runs.resumable import resume_object_records
from diagrams.station.config import ProtocolConfig, load_station_config
from hand_models import moved_grasps
from learned.refiner.model import REFINER_WEIGHTS
from learned.shipped import shipped_holdout
from learned.threads import torch_threads

UNMOVED = "unmoved"
VARIANTS = ("3,3,1,0", "3,0,1,0", "0,3,1,0", "3,3,0.5,0", "3,3,1,0.02")


def parse_variant(text: str) -> tuple[int, int, float, float]:
    """J,P,S,G: joint steps, pose steps, step scale, acceptance margin."""
    try:
        joints, pose, scale, gain = text.split(",")
        return int(joints), int(pose), float(scale), float(gain)
    except ValueError:
        raise argparse.ArgumentTypeError(f"variant '{text}': expected J,P,S,G, e.g. 3,3,1,0") from None


def _object_records(task: tuple) -> tuple[str, list[dict], str | None]:
    """(id, records of the unmoved candidates and of every variant, error) of one object."""
    object_id, verify, candidates, variants, seed, cloud_name = task
    try:
        library, hand = worker_context()
        asset = library.load(object_id)
        config = load_station_config()
        method = make_method("palm-diffusion")
        cloud = benchmark_clouds(asset, hand, seed, (cloud_name,))[cloud_name]
        p_OK, points, views = cloud.planning_frame()
        request = grasp_request(method, asset, hand, config, candidates, verify, seed)
        request = dataclasses.replace(request, points_O=points, normals_O=cloud.normals_O, views=views)
        hand_K = VerifierInCloudFrame(request.verifier, p_OK)
        runner = RolloutRunner(hand, asset, config)
        refiner, encoder = load_refiner(REFINER_WEIGHTS[0])
        with torch_threads(1):
            base = method.propose(dataclasses.replace(request, verifier=None, num_grasps=candidates)).q
            split = split_for_verification(base, points, cloud.normals_O, hand, verify, views=views)
            verified = [settle_close(hand_K, q, precheck=False) for q in split.to_verify]
            good = np.array([v is not None and v.precheck_failure is None for v in verified], dtype=bool)
            start = split.to_verify[good]
            if not len(start):
                return object_id, [], None
            object_feature = shipped_model(anchored=False).object_feature(points)
            passes = CloudPreCheck.of_cloud(hand, points, cloud.normals_O, ProtocolConfig(), views).passes
            with torch.no_grad():
                z_t = encoder(np.stack([v.pressure for v, g in zip(verified, good) if g]),
                              np.stack([v.theta for v, g in zip(verified, good) if g]))
            moved_q = {}
            for variant in variants:
                joints, pose, scale, gain = parse_variant(variant)
                final, moved, refined = refine_passing(refiner, start, z_t, object_feature, hand, passes, joints,
                                                       pose, scale, gain)
                moved_q[variant] = (final, moved, refined.initial_value.numpy(), refined.value.numpy())
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    unmoved = [runner.run(q, disturbance=False).to_record() for q in moved_grasps(start, p_OK)]
    records = [{"object_id": object_id, "source": asset.source, "category": asset.category, "condition": UNMOVED,
                "grasp_index": i, "moved": False, **rollout} for i, rollout in enumerate(unmoved)]
    for variant, (final, moved, before, after) in moved_q.items():
        for i, q in enumerate(moved_grasps(final, p_OK)):
            rollout = runner.run(q, disturbance=False).to_record() if moved[i] else unmoved[i]
            records.append({"object_id": object_id, "source": asset.source, "category": asset.category,
                            "condition": variant, "grasp_index": i, "moved": bool(moved[i]),
                            "critic_before": float(before[i]), "critic_after": float(after[i]), **rollout})
    return object_id, records, None


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=39)
    parser.add_argument("--verify", type=int, default=16)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--variants", type=str, nargs="+", default=list(VARIANTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cloud", choices=CLOUDS, default="full",
                        help="plan from the whole surface cloud, or from one or two camera views")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/actor_tuning"))
    args = parser.parse_args()
    for variant in args.variants:
        parse_variant(variant)
    settings = {k: v for k, v in vars(args).items() if k not in ("workers", "out")
                and (k != "cloud" or v != "full")}  # records from before --cloud stay comparable
    ids = list(shipped_holdout("selection", args.objects))
    records = resume_object_records(_object_records, ids,
                                    (args.verify, args.candidates, args.variants, args.seed, args.cloud),
                                    args.out, settings, args.workers)
    base = [r for r in records if r["condition"] == UNMOVED]
    print(f"selection holdout: {len({r['object_id'] for r in base})} objects, {len(base)} verified candidates "
          f"(the proxy's best {args.verify} of {args.candidates}; cloud: {args.cloud})")
    print(f"{UNMOVED:<12} {format_rates(summarize(base, disturbance=False, seed=args.seed))}")
    outcome = {(r["object_id"], r["grasp_index"]): r["success"] for r in base}
    for variant in args.variants:
        group = [r for r in records if r["condition"] == variant]
        moved = [r for r in group if r["moved"]]
        fixed = sum(r["success"] and not outcome[r["object_id"], r["grasp_index"]] for r in moved)
        broken = sum(not r["success"] and outcome[r["object_id"], r["grasp_index"]] for r in moved)
        first = [[r for r in g if r["grasp_index"] == 0] for g in (group, base)]
        print(f"{variant:<12} moved {len(moved)}, fixed {fixed}, broken {broken}; "
              f"{format_rates(summarize(group, disturbance=False, seed=args.seed))}; minus unmoved "
              f"{format_difference(paired_difference(group, base, args.seed))}; the proxy's best "
              f"{format_difference(paired_difference(*first, args.seed))}")


if __name__ == "__main__":
    main()
