"""Prints core-seconds per settle-close-hold rollout, per verification (phases 1-3) and per
six-direction disturbance test, with a profile of where a rollout's time goes; optionally
for two checkouts side by side on the same grasps.

    python benchmarks/rollout_cost.py [--objects 6] [--grasps 8] [--against /path/to/other/checkout]

Heuristic grasps on seen-split objects (the first --objects of the seeded pick, seed 0), in
one process per checkout (one core). Pre-check failures are not simulated and not counted.
With ``--against``, this script runs once per object under each checkout (``PYTHONPATH``),
alternating between them object by object so that both see the same machine load, and
prints both columns. ``--profile`` adds a cProfile breakdown of the rollouts (this checkout).
"""

import argparse
import cProfile
import json
import os
import pstats
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

PRECHECK = ("penetration", "invalid")


def measure(object_id: str, grasps: int) -> dict:
    """Core-seconds of each grasp's rollout, verification and disturbance test on one object."""
    from diagrams.protocol.rollout import RolloutRunner
    from diagrams.runs.propose import propose_grasps
    from diagrams.station.config import load_station_config
    from hand_models import HandSpec
    from object_models import ObjectLibrary
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    asset = library.load(object_id)
    ranked, _ = propose_grasps("heuristic", asset, hand, config, 64, grasps, 0)
    build = time.process_time()
    runner = RolloutRunner(hand, asset, config)
    verifier = RolloutRunner(hand, asset, config, verification=True)
    build = time.process_time() - build
    rows = []
    for q in ranked.q:
        result = runner.run(q)
        if result.outcome.reason in PRECHECK:
            continue
        cpu = time.process_time()
        verifier.verify(q)
        verification = time.process_time() - cpu
        cpu = time.process_time()
        robust = runner.run(q, disturbance=True)
        rows.append({"rollout": result.cpu_s, "wall": result.wall_s, "verification": verification,
                     "disturbance": time.process_time() - cpu, "reason": result.outcome.reason,
                     "robust": robust.robust})
    return {"object_id": object_id, "build": build, "rows": rows}


def _worker(args) -> None:
    for object_id in args.worker:
        print(json.dumps(measure(object_id, args.grasps)), flush=True)


def _run_under(checkout: Path, object_id: str, grasps: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    out = subprocess.run([sys.executable, __file__, "--grasps", str(grasps), "--worker", object_id], env=env,
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.splitlines()[-1])


def _summary(results: list[dict]) -> dict:
    rows = [r for result in results for r in result["rows"]]
    column = {key: np.array([r[key] for r in rows]) for key in ("rollout", "verification", "disturbance")}
    return {"rollouts": len(rows), **{key: (values.mean(), np.median(values)) for key, values in column.items()},
            "build": np.mean([r["build"] for r in results]),
            "sr": np.mean([r["reason"] == "success" for r in rows]) if rows else float("nan")}


def _print(columns: dict[str, dict]) -> None:
    names = list(columns)
    print(f"{'':<40}" + "".join(f"{name:>28}" for name in names))
    rows = [("rollouts simulated", lambda s: f"{s['rollouts']}"),
            ("SR of the simulated grasps", lambda s: f"{s['sr']:.3f}"),
            ("core-s per rollout (mean, median)", lambda s: f"{s['rollout'][0]:.3f}, {s['rollout'][1]:.3f}"),
            ("core-s per verification (phases 1-3)", lambda s: f"{s['verification'][0]:.3f}, "
                                                              f"{s['verification'][1]:.3f}"),
            ("core-s per rollout + six-direction test", lambda s: f"{s['disturbance'][0]:.3f}, "
                                                                 f"{s['disturbance'][1]:.3f}"),
            ("core-s per station build (2 runners)", lambda s: f"{s['build']:.3f}")]
    for label, cell in rows:
        print(f"{label:<40}" + "".join(f"{cell(columns[name]):>28}" for name in names))


def _profile(object_ids: list[str], grasps: int) -> None:
    """cProfile of the rollouts alone: Drake's C++ (AdvanceTo's own time) against our Python."""
    from diagrams.protocol.rollout import RolloutRunner
    from diagrams.runs.propose import propose_grasps
    from diagrams.station.config import load_station_config
    from hand_models import HandSpec
    from object_models import ObjectLibrary
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    jobs = []
    for object_id in object_ids:
        asset = library.load(object_id)
        jobs.append((RolloutRunner(hand, asset, config), propose_grasps("heuristic", asset, hand, config, 64,
                                                                        grasps, 0)[0].q))
    profile = cProfile.Profile()
    profile.enable()
    for runner, qs in jobs:
        for q in qs:
            runner.run(q)
    profile.disable()
    stats = pstats.Stats(profile).stats
    total = sum(tt for (_, _, tt, _, _) in stats.values())
    groups: dict[str, float] = {}
    for (filename, _, name), (_, _, tt, _, _) in stats.items():
        if "AdvanceTo" in name or "Initialize" in name:
            key = "Drake simulator (C++: plant step, contact solver, geometry, framework)"
        elif "/diagrams/" in filename or "/learned/" in filename or "/object_models/" in filename:
            key = f"our Python: {Path(filename).parent.name}/{Path(filename).name}"
        elif "torch" in filename or "torch" in name:
            key = "torch (tactile field)"
        else:
            key = "other Python and pydrake bindings"
        groups[key] = groups.get(key, 0.0) + tt
    print(f"profile of {sum(len(q) for _, q in jobs)} rollouts ({total:.2f} s under cProfile):")
    for key, seconds in sorted(groups.items(), key=lambda kv: -kv[1])[:12]:
        print(f"  {100 * seconds / total:5.1f}%  {key}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=6)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--against", type=Path, default=None, help="another checkout to measure side by side")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--worker", nargs="+", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return _worker(args)
    from diagrams.runs.objects import select_objects
    from object_models import ObjectLibrary
    object_ids = select_objects(ObjectLibrary.default(), "seen", args.objects, seed=0)
    here = Path(__file__).resolve().parents[1]
    checkouts = {"this checkout": here} if args.against is None else {
        f"{args.against.name} (against)": args.against.resolve(), "this checkout": here}
    results: dict[str, list[dict]] = {name: [] for name in checkouts}
    for object_id in object_ids:
        for name, checkout in checkouts.items():
            results[name].append(_run_under(checkout, object_id, args.grasps))
        print(f"{object_id}: " + ", ".join(f"{name} {np.mean([r['rollout'] for r in rs[-1]['rows']]):.3f}"
                                          for name, rs in results.items() if rs[-1]["rows"]), flush=True)
    _print({name: _summary(rs) for name, rs in results.items()})
    if args.profile:
        _profile(object_ids[:3], args.grasps)


if __name__ == "__main__":
    main()
