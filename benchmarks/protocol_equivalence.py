"""Outcomes of a fixed grasp set under two versions of the station: how many differ, and why.

    python benchmarks/protocol_equivalence.py make --out runs/equivalence/grasps.json [--objects 25]
    python benchmarks/protocol_equivalence.py run runs/equivalence/grasps.json --out runs/equivalence/new.jsonl
    PYTHONPATH=/path/to/old/checkout python benchmarks/protocol_equivalence.py run ... --out old.jsonl
    python benchmarks/protocol_equivalence.py compare old.jsonl new.jsonl

``make`` writes a fixed set of grasps (per seen object: the top four of the heuristic and the
top four of palm-diffusion, from each object's seeded generator). ``run`` executes each
under settle-close-hold in this process with whichever ``RolloutRunner`` the importable
checkout provides (resumable: finished grasps are kept), without the disturbance test.
``compare`` prints how many outcomes differ, with their reasons, displacements and closing
times side by side, and the core-seconds per simulated rollout of both.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from hand_models import HandSpec
from object_models import ObjectLibrary

METHODS = ("heuristic", "palm-diffusion")


def _from_checkout(module: str, old_module: str, name: str):
    """``name`` from ``diagrams.runs.<module>``, or, in a checkout from before the diagrams/
    subpackages, from ``diagrams.<old_module>``."""
    import importlib
    try:
        return getattr(importlib.import_module(f"diagrams.runs.{module}"), name)
    except ImportError:
        return getattr(importlib.import_module(f"diagrams.{old_module}"), name)


def make(args) -> None:
    """The grasp set, from this checkout (it is made once and run under both)."""
    from diagrams.runs.objects import select_objects
    from diagrams.runs.propose import propose_grasps
    from diagrams.station.config import load_station_config
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    grasps = []
    for object_id in select_objects(library, "seen", args.objects, seed=args.seed):
        asset = library.load(object_id)
        for method in METHODS:
            ranked, _ = propose_grasps(method, asset, hand, config, 64, args.per_method, args.seed)
            grasps += [{"object_id": object_id, "method": method, "q": [float(v) for v in q]} for q in ranked.q]
        print(f"{object_id}: {len(grasps)} grasps so far")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(grasps))


def run(args) -> None:
    RolloutRunner = _from_checkout("rollout", "rollout", "RolloutRunner")
    grasps = json.loads(args.grasps.read_text())
    done = len(args.out.read_text().splitlines()) if args.out.exists() else 0
    library, hand = ObjectLibrary.default(), HandSpec.load()
    runner, runner_object = None, None
    with open(args.out, "a") as log:
        for index, grasp in enumerate(grasps[done:], start=done):
            if grasp["object_id"] != runner_object:
                runner_object = grasp["object_id"]
                runner = RolloutRunner(hand, library.load(runner_object))
            result = runner.run(np.asarray(grasp["q"]))
            log.write(json.dumps({"index": index, "object_id": runner_object, "method": grasp["method"],
                                  "reason": result.outcome.reason, "displacement": _number(result.outcome.displacement),
                                  "closed_at": _number(result.closed_at), "cpu_s": result.cpu_s}) + "\n")
            log.flush()
    print(f"{len(grasps)} grasps in {args.out}")


def _number(x):
    return None if x is None or not np.isfinite(x) else float(x)


def compare(args) -> None:
    a, b = ([json.loads(line) for line in path.read_text().splitlines()] for path in (args.a, args.b))
    if len(a) != len(b):
        raise SystemExit(f"{args.a} has {len(a)} grasps, {args.b} has {len(b)}")
    differing = [(x, y) for x, y in zip(a, b) if x["reason"] != y["reason"]]
    closing = [(x, y) for x, y in zip(a, b) if x["closed_at"] != y["closed_at"]]
    same = [abs(x["displacement"] - y["displacement"]) for x, y in zip(a, b)
            if x["reason"] == y["reason"] and x["displacement"] is not None and y["displacement"] is not None]
    print(f"grasps: {len(a)}; outcomes that differ: {len(differing)}; closing times that differ: {len(closing)}; "
          f"largest displacement difference where the outcomes agree: {max(same, default=0.0):.3g} m")
    for x, y in differing:
        print(f"  #{x['index']:>3} {x['object_id']:<30} {x['method']:<15} {x['reason']:>8} -> {y['reason']:<8} "
              f"displacement {_mm(x['displacement'])} -> {_mm(y['displacement'])} mm, "
              f"closed at {x['closed_at']} -> {y['closed_at']} s")
    for name, records in ((args.a, a), (args.b, b)):
        cpu = np.array([r["cpu_s"] for r in records if r["closed_at"] is not None])
        print(f"{name}: SR {np.mean([r['reason'] == 'success' for r in records]):.3f}; core-s per simulated "
              f"rollout mean {cpu.mean():.3f}, median {np.median(cpu):.3f} ({len(cpu)} rollouts)")


def _mm(x):
    return "  nan" if x is None else f"{1e3 * x:5.1f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    m = commands.add_parser("make")
    m.add_argument("--out", type=Path, required=True)
    m.add_argument("--objects", type=int, default=25)
    m.add_argument("--per-method", type=int, default=4)
    m.add_argument("--seed", type=int, default=0)
    r = commands.add_parser("run")
    r.add_argument("grasps", type=Path)
    r.add_argument("--out", type=Path, required=True)
    c = commands.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = parser.parse_args()
    start = time.perf_counter()
    {"make": make, "run": run, "compare": compare}[args.command](args)
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
