"""The ``palmgrasp`` command: ``demo``, ``grasp``, ``eval``, ``dataset``, ``train``, ``hand-sim``, ``pick`` and
``list`` (the registered methods, or the library's object ids with their categories and splits)."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import logging
import os
import sys
from pathlib import Path

# ``palmgrasp train MODEL``: the module whose ``main(argv)`` trains it.
TRAINERS = {"where2grasp": "learned.training.where2grasp", "diffusion": "learned.training.diffusion",
            "tactile-encoder": "learned.training.tactile_encoder", "refiner": "learned.training.refiner",
            "completion": "learned.training.completion"}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="palmgrasp", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    demo = commands.add_parser("demo", help="the best method beside palm-diffusion on the bundled object, "
                                            "with replays and PNGs")
    demo.add_argument("--out", type=Path, default=Path("demo_out"))
    demo.add_argument("--object", default=None,
                      help="object id (palmgrasp list objects; default: the bundled procedural can)")
    demo.add_argument("--grasps", type=int, default=8)
    demo.add_argument("--method", nargs="+", default=None,
                      help="grasp methods to run side by side (palmgrasp list methods; default: tactile-refined "
                           "and palm-diffusion)")
    grasp = commands.add_parser("grasp", help="a method's grasps on your own mesh (STL, OBJ, PLY) or point cloud")
    source = grasp.add_mutually_exclusive_group(required=True)
    source.add_argument("--mesh", type=Path, help="the object's mesh file, z up")
    source.add_argument("--cloud", type=Path,
                        help="a point cloud file, z up, metres (PLY, or NPZ with points [normals] [viewpoint]); "
                             "methods that work from a cloud alone only, no simulation")
    grasp.add_argument("--viewpoint", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None,
                       help="with --cloud: the camera's position in the cloud's frame (m), for a file that gives "
                            "none, so the hand keeps out of the space behind what the camera saw")
    grasp.add_argument("--scale", type=float, default=1.0, help="metres per file unit (0.001 for millimetres)")
    grasp.add_argument("--method", default=None, help="grasp method (palmgrasp list methods; default: "
                                                      "tactile-refined, from a cloud palm-diffusion)")
    grasp.add_argument("--grasps", type=int, default=8)
    grasp.add_argument("--candidates", type=int, default=64, help="candidate budget")
    grasp.add_argument("--seed", type=int, default=0)
    grasp.add_argument("--out", type=Path, default=Path("grasp_out"))
    grasp.add_argument("--no-sim", action="store_true", help="propose only: no settle-close-hold, no replays")
    evaluate = commands.add_parser("eval", help="evaluate a grasp method under protocol v1")
    evaluate.add_argument("--method", required=True, help="a registered grasp method (palmgrasp list methods)")
    evaluate.add_argument("--split", choices=["seen", "unseen"], help="the library's split (or --objects-dir)")
    evaluate.add_argument("--objects", type=int, default=None, help="number of objects of the split")
    evaluate.add_argument("--objects-dir", type=Path, default=None,
                          help="instead of --split and --objects: every STL/OBJ/PLY file in this folder (metres)")
    evaluate.add_argument("--grasps", type=int, default=8, help="G, grasps executed per object")
    evaluate.add_argument("--candidates", type=int, default=64, help="candidate budget per object")
    evaluate.add_argument("--out", type=Path, required=True)
    evaluate.add_argument("--seed", type=int, default=0)
    evaluate.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    evaluate.add_argument("--ray-address", default=None,
                          help="run objects on this Ray cluster ('auto', 'ray://host:10001', or 'local')")
    evaluate.add_argument("--no-disturbance", action="store_true", help="skip the six-direction test")
    evaluate.add_argument("--config", default=None, help="station YAML (default: protocol v1)")
    evaluate.add_argument("--time-step", type=float, default=None, help="override plant.time_step (s)")
    evaluate.add_argument("--store-tactile", action="store_true",
                          help="write each grasp's settled tactile signature to DIR/tactile/")
    evaluate.add_argument("--tactile-period", type=float, default=None,
                          help="with --store-tactile: also a time series sampled every this many s")
    dataset = commands.add_parser("dataset", help="build or inspect a physics-validated grasp + tactile dataset")
    dataset_commands = dataset.add_subparsers(dest="dataset_command", required=True)
    build = dataset_commands.add_parser("build", help="label a generator's grasps with settle-close-hold (resumable)")
    build.add_argument("--generator", required=True, help="a registered grasp method")
    build.add_argument("--split", required=True, choices=["seen", "unseen"])
    build.add_argument("--objects", type=int, default=None, help="number of objects of the split (a seeded pick)")
    build.add_argument("--training-pool", action="store_true",
                       help="every seen object outside the frozen holdout (object_models/holdout.py); "
                            "with --objects N a seeded pick of N of them")
    build.add_argument("--sources", nargs="+", default=None,
                       help="with --training-pool: only objects of these sources (e.g. procedural ycb)")
    build.add_argument("--grasps-per-object", type=int, required=True)
    build.add_argument("--candidates", type=int, default=None,
                       help="the generator's candidate budget (default: --grasps-per-object)")
    build.add_argument("--perturbed-grasps", type=int, default=0,
                       help="grasps per object also run after a joints and a pose move (the refiner's scale)")
    build.add_argument("--out", type=Path, required=True)
    build.add_argument("--seed", type=int, default=0)
    build.add_argument("--config", default=None, help="station YAML (default: protocol v1)")
    build.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    build.add_argument("--ray-address", default=None,
                       help="run objects on this Ray cluster ('auto', 'ray://host:10001', or 'local')")
    views = dataset_commands.add_parser("views", help="render what a camera above a table sees of training-pool "
                                                      "objects, for training on views (resumable)")
    views.add_argument("--out", type=Path, required=True)
    views.add_argument("--objects", type=int, default=None,
                       help="a seeded pick of this many training-pool objects (default: all of them)")
    views.add_argument("--sources", nargs="+", default=None, help="only objects of these sources")
    views.add_argument("--views", type=int, default=4, help="views per object, each from its own direction")
    views.add_argument("--seed", type=int, default=0)
    views.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    info = dataset_commands.add_parser("info", help="counts and success ratio per category")
    info.add_argument("dir", type=Path)
    hand_sim = commands.add_parser("hand-sim",
                                   help="a simulated hand on LCM, in real time (diagrams/station/hand_sim.py)")
    hand_sim.add_argument("--object", default=None, help="object id (default: the bundled procedural can)")
    hand_sim.add_argument("--lcm", default=None, help="LCM URL (default: the config's hand_driver bus)")
    hand_sim.add_argument("--duration", type=float, default=None, help="simulated s (default: until Ctrl-C)")
    hand_sim.add_argument("--config", default=None, help="station YAML (default: protocol v1, LcmHandDriver)")
    hand_sim.add_argument("--object-at", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                          help="the object's bounding-box centre in W, m (default: in front of the palm); "
                               "for pick: 0 0.5 0")
    hand_sim.add_argument("--restore-object", action="store_true",
                          help="before each palm request, put the object back where it started (a simulation "
                               "idealisation: the floating object otherwise stays where the last close pushed it)")
    picking = commands.add_parser("pick", help="plan from the camera, verify k candidates by closing the hand, "
                                               "execute: against the hand and camera on LCM (diagrams/runs/pick.py)")
    picking.add_argument("--lcm", default=None, help="LCM URL (default: the config's hand_driver bus)")
    picking.add_argument("--config", default=None, help="station YAML with an LcmHandDriver and a camera "
                                                        "(default: diagrams/station/pick_station.yaml)")
    picking.add_argument("--verify", type=int, default=4, help="k: candidates to close the hand at (1 to --candidates)")
    picking.add_argument("--candidates", type=int, default=64)
    picking.add_argument("--grasps", type=int, default=8, help="ranked grasps recorded (the first is executed)")
    picking.add_argument("--seed", type=int, default=0)
    picking.add_argument("--camera", default=None, help="the camera to plan from (default: the config's first)")
    picking.add_argument("--crop-center", type=float, nargs=3, default=(0.0, 0.5, 0.0), metavar=("X", "Y", "Z"),
                         help="the workspace's centre in W, m")
    picking.add_argument("--crop-half-width", type=float, default=0.15, help="the workspace box's half-width, m")
    picking.add_argument("--out", type=Path, default=Path("pick_out"))
    listing = commands.add_parser("list", help="the grasp methods, or the object ids (with category and split)")
    listing.add_argument("what", choices=["methods", "objects"])
    listing.add_argument("--split", choices=["seen", "unseen"], default=None, help="objects of one split only")
    train = commands.add_parser("train", help="train a learned model on the seen split (resumable)")
    train.add_argument("model", choices=list(TRAINERS))
    train.add_argument("options", nargs=argparse.REMAINDER,
                       help="the trainer's options, e.g. --out runs/where2grasp [--epochs N] [--config F.yaml]")
    return parser


# The exit status of a command whose stdout was closed early: a shell's for a SIGPIPE (128 + 13).
BROKEN_PIPE_STATUS = 141
INTERRUPTED_STATUS = 130  # a shell's for SIGINT (128 + 2): Ctrl-C


def main(argv: list[str] | None = None) -> int:
    """Runs ``palmgrasp`` on ``argv``; its exit status (2: an error it names in one line, an
    OS error included; `BROKEN_PIPE_STATUS`: stdout was closed before the command ended;
    `INTERRUPTED_STATUS`: Ctrl-C, with one line saying how to resume where a command can)."""
    args = _parser().parse_args(argv)
    try:
        with _without_meshcat_url():
            status = _run(args)
        sys.stdout.flush()  # a closed stdout raises here, not at the interpreter's exit
    except BrokenPipeError:  # `palmgrasp list objects | head`: the reader is gone, end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # what is still buffered goes nowhere
        return BROKEN_PIPE_STATUS
    except KeyboardInterrupt:
        print(f"\npalmgrasp {_name(args)}: interrupted{_how_to_resume(args)}", file=sys.stderr)
        return INTERRUPTED_STATUS
    except (ValueError, KeyError, OSError) as error:  # OSError: no such file, not a directory, permission, ...
        print(f"palmgrasp {_name(args)}: error: {error}", file=sys.stderr)
        return 2
    return status


def _name(args) -> str:
    """The command as typed: ``eval``, ``dataset build``, ``train diffusion``."""
    if args.command == "dataset":
        return f"dataset {args.dataset_command}"
    if args.command == "train":
        return f"train {args.model}"
    return args.command


def _how_to_resume(args) -> str:
    """What an interrupted command's line adds: the commands that resume say how."""
    if args.command in ("eval", "train") or (
            args.command == "dataset" and args.dataset_command in ("build", "views")):
        return "; run the same command again to resume (what is finished is kept)"
    return ""


@contextlib.contextmanager
def _without_meshcat_url():
    """Drops Drake's log line "Meshcat listening for connections at URL" while a command runs:
    every command's Meshcat ends with its process, so the URL would be dead when read (the
    replays are HTML files in --out)."""
    drake = logging.getLogger("drake")
    drake.addFilter(_not_meshcat_url)
    try:
        yield
    finally:
        drake.removeFilter(_not_meshcat_url)


def _not_meshcat_url(record: logging.LogRecord) -> bool:
    return not record.getMessage().startswith("Meshcat listening for connections")


def _run(args) -> int:
    """Runs the parsed command; its exit status."""
    from diagrams.methods.registry import DEFAULT_CLOUD_METHOD, DEFAULT_METHOD
    if args.command == "grasp" and args.viewpoint is not None and args.cloud is None:
        raise ValueError("--viewpoint is the camera's position for --cloud; a mesh has no viewpoint")
    if args.command in ("grasp", "demo"):
        from diagrams.runs.manifest import check_output_directory
        check_output_directory(args.out)  # before the mesh is processed or a grasp proposed
    if args.command == "demo":
        from diagrams.demo import run_demo
        from object_models import DEFAULT_OBJECT_ID
        run_demo(args.out, args.object or DEFAULT_OBJECT_ID, grasps=args.grasps,
                 **({"methods": tuple(args.method)} if args.method else {}))
    elif args.command == "grasp" and args.cloud is not None:
        from diagrams.runs.cloud_grasps import grasp_cloud_file
        grasp_cloud_file(args.cloud, args.method or DEFAULT_CLOUD_METHOD, grasps=args.grasps,
                         candidates=args.candidates, seed=args.seed, out=args.out, viewpoint=args.viewpoint)
    elif args.command == "grasp":
        from diagrams.runs.own_object import grasp_own_object
        grasp_own_object(args.mesh, args.scale, args.method or DEFAULT_METHOD, grasps=args.grasps,
                         candidates=args.candidates, seed=args.seed, out=args.out, sim=not args.no_sim)
    elif args.command == "hand-sim":
        from diagrams.station.hand_sim import run_hand_sim
        run_hand_sim(args.object, lcm_url=args.lcm, duration=args.duration, config=args.config,
                     object_at=args.object_at, restore=args.restore_object)
    elif args.command == "pick":
        from diagrams.runs.pick import PickSettings, run_pick
        run_pick(args.lcm, args.config, PickSettings(args.verify, args.candidates, args.grasps, args.seed, args.camera,
                                                     tuple(args.crop_center), args.crop_half_width), args.out)
    elif args.command == "dataset":
        _dataset(args)
    elif args.command == "list":
        _list(args)
    elif args.command == "train":
        importlib.import_module(TRAINERS[args.model]).main(args.options)
    else:
        from diagrams.runs.evaluation import EvalSettings, run_evaluation
        from diagrams.station.config import resolve_station_yaml
        split, objects = _eval_objects(args)
        settings = EvalSettings(args.method, split, objects, args.grasps, args.candidates,
                                seed=args.seed, disturbance=not args.no_disturbance,
                                station_config=resolve_station_yaml(args.config, args.time_step),
                                store_tactile=args.store_tactile, tactile_period=args.tactile_period,
                                objects_dir=None if args.objects_dir is None else str(args.objects_dir))
        summary = run_evaluation(settings, args.out, workers=args.workers, ray_address=args.ray_address)
        print(json.dumps(summary, indent=2))
        if summary["grasps"] == 0:
            print(f"palmgrasp eval: error: no grasp was executed ({summary['object_errors']} object errors in "
                  f"{args.out / 'errors.jsonl'})", file=sys.stderr)
            return 1
    return 0


def _eval_objects(args) -> tuple[str, int]:
    """(split, objects) of ``eval``: --split with --objects, or --objects-dir alone (split 'user',
    every file in it)."""
    if args.objects_dir is None:
        if args.split is None or args.objects is None:
            raise ValueError("--split and --objects are required (or --objects-dir DIR instead of both)")
        return args.split, args.objects
    if args.split is not None or args.objects is not None:
        raise ValueError(f"--objects-dir '{args.objects_dir}': evaluates every mesh in it; not with --split or "
                         f"--objects")
    from object_models.user_mesh import SPLIT
    return SPLIT, 0


def _list(args) -> None:
    if args.what == "methods":
        print("\n".join(method_rows()))
        return
    from object_models import ObjectLibrary
    library = ObjectLibrary.default()
    for object_id in library.ids(split=args.split):
        info = library.info(object_id)
        print(f"{object_id:<36}{info.category:<28}{info.split}")


def method_rows() -> list[str]:
    """``palmgrasp list methods``: a legend, a header and one row per registered method with
    what it needs (yes or -) and its description, the defaults marked."""
    from diagrams.methods.registry import DEFAULT_CLOUD_METHOD, DEFAULT_METHOD, method_info, method_names
    defaults = {DEFAULT_METHOD: " (the default)", DEFAULT_CLOUD_METHOD: " (the default from a cloud)"}
    names = method_names()
    column = max(24, 2 + max(map(len, names)))  # a method of one's own may have a long name
    rows = ["model: needs the object's model (a mesh); cloud: works from a point cloud alone; "
            "tactile: reads the hand's tactile signatures",
            f"{'method':<{column}}{'model':<7}{'cloud':<7}{'tactile':<9}description"]
    for name in names:
        info = method_info(name)
        needs = "".join(f"{'yes' if need else '-':<{width}}" for need, width in
                        ((info.needs_model, 7), (info.from_cloud, 7), (info.tactile, 9)))
        rows.append(f"{name:<{column}}{needs}{info.description}{defaults.get(name, '')}")
    return rows


def _build_objects(args) -> tuple[int, tuple[str, ...] | None]:
    """(objects, object_ids) of ``dataset build``: --objects N (a seeded pick of the split), or
    --training-pool [--sources ...] (`_training_pool_ids`)."""
    if not args.training_pool:
        if args.sources is not None:
            raise ValueError("--sources: only with --training-pool")
        if args.objects is None:
            raise ValueError("--objects is required (or --training-pool [--sources ...] instead)")
        return args.objects, None
    if args.split != "seen":
        raise ValueError(f"--training-pool: seen objects outside the holdout; needs --split seen, not {args.split}")
    ids = _training_pool_ids(args)
    return len(ids), ids


def _training_pool_ids(args) -> tuple[str, ...]:
    """Every seen object training may use (of --sources, when given), or with --objects N a
    seeded pick of N of them."""
    from object_models import ObjectLibrary
    from object_models.holdout import training_pool
    from object_models.library import seeded_pick
    ids = training_pool(ObjectLibrary.default(), None if args.sources is None else tuple(args.sources))
    if args.objects is not None:
        if args.objects > len(ids):
            raise ValueError(f"--objects {args.objects}: the training pool has {len(ids)} such objects")
        ids = sorted(seeded_pick(ids, args.objects, args.seed))
    return tuple(ids)


def _dataset(args) -> None:
    from diagrams.runs.dataset_build import BuildSettings, build_dataset, dataset_info, format_info
    from diagrams.station.config import resolve_station_yaml
    if args.dataset_command == "info":
        print(format_info(dataset_info(args.dir)))
        return
    if args.dataset_command == "views":
        from diagrams.runs.view_cache import ViewCacheSettings, build_view_cache
        counts = build_view_cache(ViewCacheSettings(_training_pool_ids(args), args.views, args.seed), args.out,
                                  workers=args.workers)
        print(f"view cache {args.out}: {counts['objects']} objects, {counts['views']} views, "
              f"{counts['object_errors']} object errors")
        return
    objects, object_ids = _build_objects(args)
    settings = BuildSettings(args.generator, args.split, objects, args.grasps_per_object,
                             candidates=args.candidates, seed=args.seed,
                             station_config=resolve_station_yaml(args.config), object_ids=object_ids,
                             perturbed_grasps=args.perturbed_grasps)
    info = build_dataset(settings, args.out, workers=args.workers, ray_address=args.ray_address)
    print(format_info(info))
    run = info["this_run"]
    print(f"this run: {run['labelled_grasps']} labelled grasps in {run['wall_s']:.0f} s on {run['workers']} "
          f"workers, {run['grasps_per_core_hour']:.0f} per core-hour")


if __name__ == "__main__":
    sys.exit(main())
