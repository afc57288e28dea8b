"""Prints the SR of a method planning from a cloud alone, per cloud: the object's full surface
cloud, one simulated depth-camera view, and two fused views; overall and per object source,
with the camera's render + cloud time per view.

    python benchmarks/partial_view_sr.py [--method palm-diffusion] [--split unseen] [--objects 100]
        [--grasps 8] [--candidates 64] [--seed 0] [--conditions full "one view" "two views"]
        [--view-centre-offset X] [--weights DIR] [--contact-weight W] [--completion-allowance A | --no-completion]
        [--seen-cloud]
        [--workers N] [--out runs/partial_view_sr] [--compare DIR]

Objects: ``--split unseen``, the seeded choice of the unseen split that ``palmgrasp eval
--split unseen`` and `benchmarks/method_sr.py` take for the same seed, or ``report``, the first
objects of the seen split's report holdout (or, to choose settings, its selection holdout;
`diagrams.runs.objects.benchmark_objects`); ``--weights`` tries a diffusion method's candidate weights
on the selection holdout only, and ``--contact-weight`` its ranking with another weight on the
contact-coverage term (`DiffusionMethod.contact_weight`): 0, the ranking before the term, on any
split (its runs carry no weight in their settings), another weight than the shipped
`CONTACT_WEIGHT` on the selection holdout only. From views the stand-in reads the learned
view completion (`diagrams.methods.grasp_projection.CloudPreCheck`; its weights' digest and
allowance are in the run's settings): ``--completion-allowance`` tries a diffusion method's
stand-in with another allowance on the selection holdout only, ``--no-completion`` without the
completion on any split, also for a method that proposes with one (its runs, from
before it, carry none). From views a diffusion method also plans on the cloud the completion
completes (`diagrams.methods.completed_cloud`; the run's settings say ``completed_cloud``);
``--seen-cloud`` plans on the seen cloud, as the runs before it did. Views (`diagrams.runs.benchmark_clouds`):
the camera of ``diagrams/station/camera_station.yaml`` sees the object from two fixed, seeded
directions of a camera above a table (the upper hemisphere of O, seeded per object and recorded
with each grasp as ``view_directions_O``), 0.5 m away; one view is the first direction, two
views fuse both. Each view's cloud is cropped, its normals estimated, 1024 points kept.
Every cloud goes through the cloud-only path (`diagrams.runs.cloud_grasps.grasps_from_cloud`:
the cloud frame K, no verifier, the cloud-based penetration stand-in; a view's cloud with its
cameras' depth views, so the hand is kept out of the space they never saw; a method that
closes the hand at its candidates, ``--method tactile-refined-k8`` for one, closes the simulated
hand on the true object, as ``palmgrasp pick`` closes a real one), and the grasps are
executed on the true object under protocol v1 without the disturbance test. Prints each cloud's
SR per source, its reasons (pre-check failures and method errors among them), its paired
difference to the full cloud and, with ``--compare``, to another run on the same objects (each
cloud against the same cloud there). Resumable: an object's records are written once all its
conditions are done; a larger ``--objects`` on the same ``--out`` adds the objects it lacks.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from diagrams.methods.diffusion import CONTACT_WEIGHT, DiffusionMethod
from diagrams.methods.grasp_projection import COMPLETION_ALLOWANCE
from diagrams.methods.registry import make_method
from diagrams.protocol.rollout import RolloutRunner
from diagrams.protocol.verifier import GraspVerifier
from diagrams.runs.benchmark_clouds import CLOUDS, benchmark_clouds
from diagrams.runs.cloud_grasps import grasps_from_cloud
from diagrams.runs.evaluation import method_error_record
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import format_difference, format_rates, paired_difference, summarize
from diagrams.runs.objects import benchmark_objects, worker_context
from diagrams.runs.resumable import resume_object_records
from diagrams.station.cameras import VIEW_CENTRE_OFFSET
from diagrams.station.config import load_station_config
from learned.completion.model import DEFAULT_WEIGHTS as COMPLETION_WEIGHTS
from learned.pretrained import WEIGHTS_FILE
from learned.tensor_files import file_sha256


def _object_records(task: tuple) -> tuple[str, list[dict], str | None]:
    """(id, records of every condition with the seconds per view, error) of one object, in a worker."""
    object_id, method, overrides, grasps, candidates, seed, conditions, view_centre_offset = task
    try:
        library, hand = worker_context()
        method = make_method(method)
        for name, value in overrides.items():  # the diffusion method's candidate settings
            setattr(method, name, Path(value) if name == "weights" else value)
        asset = library.load(object_id)
        clouds = benchmark_clouds(asset, hand, seed)
        runner = RolloutRunner(hand, asset, load_station_config())
        closes_hand = method.from_cloud_with_hand
        hand_closing = GraspVerifier(hand, asset, load_station_config()) if closes_hand else None
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    records = []
    for condition in conditions:
        cloud = clouds[condition]
        common = {"object_id": object_id, "source": asset.source, "category": asset.category,
                  "condition": condition, "cloud_points": len(cloud.points_O),
                  "view_directions_O": cloud.directions_O.tolist()}
        wall0, cpu0 = time.perf_counter(), time.process_time()
        try:
            ranked = grasps_from_cloud(method, cloud.points_O, cloud.normals_O, hand, candidates, grasps, seed,
                                       object_id, views=cloud.views, verifier=hand_closing,
                                       view_centre_offset=view_centre_offset)
        except ValueError as error:  # e.g. a degenerate cloud: G failed grasps
            failed = method_error_record(f"{type(error).__name__}: {error}", False, time.perf_counter() - wall0,
                                         time.process_time() - cpu0)
            records += [{**common, "grasp_index": i, **failed} for i in range(grasps)]
            continue
        records += [{**common, "grasp_index": i, **runner.run(q, disturbance=False).to_record()}
                    for i, q in enumerate(ranked.q)]
    seconds = [clouds["one view"].seconds_per_view, clouds["two views"].seconds_per_view]
    return object_id, [{**r, "view_seconds": seconds} for r in records], None


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", default="palm-diffusion")
    parser.add_argument("--split", choices=("unseen", "report", "selection"), default="unseen",
                        help="unseen objects, or the seen split's report or selection holdout (choose settings on "
                             "the selection holdout only)")
    parser.add_argument("--conditions", nargs="+", choices=CLOUDS, default=list(CLOUDS))
    parser.add_argument("--view-centre-offset", type=float, default=VIEW_CENTRE_OFFSET,
                        help="how far behind a view's centroid the cloud frame K lies, in shadow depths")
    parser.add_argument("--weights", type=Path, default=None,
                        help="a diffusion method's weights to try instead of its shipped ones; with --split "
                             "selection only (weights are chosen there, never on unseen or report objects)")
    parser.add_argument("--contact-weight", type=float, default=None,
                        help="a diffusion method ranked with this weight on the contact-coverage term (0: "
                             "without it); a weight other than 0 and the shipped one with --split selection only")
    parser.add_argument("--completion-allowance", type=float, default=None,
                        help="a diffusion method's pre-check stand-in from views with this allowance (m) on the "
                             "learned completion's depth (`CloudPreCheck`); another than the shipped one with "
                             "--split selection only")
    parser.add_argument("--no-completion", action="store_true",
                        help="a diffusion method's stand-in from views (or a method's that proposes with one) without "
                             "the learned completion (the runs before it)")
    parser.add_argument("--seen-cloud", action="store_true",
                        help="from views, plan on the seen cloud, not the one the learned completion completes (the "
                             "runs before it)")
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/partial_view_sr"))
    parser.add_argument("--compare", type=Path, default=None,
                        help="another run's --out (e.g. before a change): paired differences per cloud")
    args = parser.parse_args()
    method = make_method(args.method)
    candidate_weight = args.contact_weight not in (None, 0.0, CONTACT_WEIGHT)
    candidate_allowance = args.completion_allowance not in (None, COMPLETION_ALLOWANCE)
    if args.no_completion and args.completion_allowance is not None:
        parser.error("--no-completion: not with --completion-allowance")
    for option, value, candidate in (("--weights", args.weights, args.weights is not None),
                                     ("--contact-weight", args.contact_weight, candidate_weight),
                                     ("--completion-allowance", args.completion_allowance, candidate_allowance),
                                     ("--no-completion", args.no_completion or None, False),
                                     ("--seen-cloud", args.seen_cloud or None, False)):
        if candidate and args.split != "selection":
            parser.error(f"{option}: a candidate is tried on --split selection only")
        either = option in ("--no-completion", "--seen-cloud")  # also a method that proposes with one
        allowed = hasattr(method, "complete_views") if either else isinstance(method, DiffusionMethod)
        if value is not None and not allowed:
            parser.error(f"{option}: {args.method} is not a diffusion method" +
                         (" or one that proposes with it" if either else ""))
    # the object count is not a setting: each object's records are its own, so a run can grow
    settings = {k: v for k, v in vars(args).items()
                if k not in ("workers", "out", "compare", "weights", "contact_weight", "objects",
                             "completion_allowance", "no_completion", "seen_cloud")}
    if args.weights is not None:  # runs with the shipped weights and ranking keep their settings as they were
        settings["weights"] = str(args.weights)
    if isinstance(method, DiffusionMethod):  # runs ranked without the term carry no weight
        contact_weight = CONTACT_WEIGHT if args.contact_weight is None else args.contact_weight
        if contact_weight:
            settings["contact_weight"] = contact_weight
    given = (("weights", None if args.weights is None else str(args.weights)), ("contact_weight", args.contact_weight),
             ("completion_allowance", args.completion_allowance))
    overrides = {name: value for name, value in given if value is not None}
    if args.no_completion:
        overrides["completion_allowance"] = None
    if args.no_completion or args.seen_cloud:
        overrides["complete_views"] = False
    if set(args.conditions) - {"full"} and not args.no_completion:  # runs from views before the completion carry none
        settings["view_completion"] = {"weights_sha256": file_sha256(COMPLETION_WEIGHTS / WEIGHTS_FILE),
                                       "allowance": overrides.get("completion_allowance", COMPLETION_ALLOWANCE)}
        if not args.seen_cloud:  # the runs that planned on the seen cloud carry none
            settings["view_completion"]["completed_cloud"] = True
    ids = benchmark_objects(args.split, args.objects, args.seed)
    start = time.perf_counter()
    task = (args.method, overrides, args.grasps, args.candidates, args.seed, tuple(args.conditions),
            args.view_centre_offset)
    records = resume_object_records(_object_records, ids, task, args.out, settings, args.workers)
    print(f"{args.method} on {len({r['object_id'] for r in records})} {args.split} objects, G = {args.grasps} of "
          f"{args.candidates}, from a cloud alone ({time.perf_counter() - start:.0f} s this run; "
          f"{len(read_jsonl(args.out / 'errors.jsonl'))} object errors)")
    groups = {condition: [r for r in records if r["condition"] == condition] for condition in args.conditions}
    before = read_jsonl(args.compare / "grasps.jsonl") if args.compare else []
    for condition, group in groups.items():
        summary = summarize(group, disturbance=False, seed=args.seed)
        print(f"{condition:<10} {format_rates(summary)}; reasons {summary['reasons']}")
        for source, rates in summary["by_source"].items():
            print(f"{'':<12}{source:<20} {format_rates(rates)}")
        if condition != "full" and "full" in groups:
            print(f"{'':<12}minus full: {format_difference(paired_difference(group, groups['full'], args.seed))}")
        if before:
            paired = paired_difference(group, [r for r in before if r["condition"] == condition], args.seed)
            print(f"{'':<12}minus {args.compare}: {format_difference(paired)}")
            for source, difference in paired["by_source"].items():
                print(f"{'':<14}{source:<20} {format_difference(difference)}")
    per_view = np.array([r["view_seconds"] for r in records
                         if r["grasp_index"] == 0 and r["condition"] == args.conditions[0]])
    if len(per_view):
        print(f"camera render + cloud per view: median {np.median(per_view[:, 0]):.3f} s (one view), "
              f"{np.median(per_view[:, 1]):.3f} s (each of two)")


if __name__ == "__main__":
    main()
