"""Calibrates the MuJoCo judge's contact settings on the selection holdout and freezes them.

    python benchmarks/mujoco_calibration.py [--objects 25] [--methods palm-diffusion heuristic]
        [--grasps-per-object 4] [--seed 0] [--set results/mujoco/calibration_grasps.jsonl]
        [--out runs/mujoco_calibration] [--freeze]

1. The calibration set (written once, then read; resumable per object): for the first
   ``--objects`` objects of the seen split's selection holdout (never a report-holdout or unseen
   object), each method's ``--grasps-per-object`` grasps (64 candidates) with their protocol v1
   outcome in Drake (`RolloutRunner.run`).
2. The grid (`GRID`): each contact setting judges the set's simulated grasps in MuJoCo; printed
   per setting: Cohen's kappa against Drake, the agreement, SR in each engine and MuJoCo's
   core-s per rollout. Each point is kept in ``--out/grid.jsonl`` (keyed by the set's sha256),
   so a second run only prints.
3. ``--freeze`` writes the best point (highest kappa, then agreement, then grid order) into
   ``mujoco_judge/settings_v1.json`` with the set's file and sha256 and every point's scores.
"""

import argparse
import dataclasses
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.jsonl import append_jsonl, read_jsonl
from diagrams.runs.propose import propose_grasps
from diagrams.station.config import load_station_config
from hand_models import HandSpec
from learned.shipped import shipped_holdout
from mujoco_judge.agreement import cohen_kappa, confusion
from mujoco_judge.settings import SETTINGS_FILE, load_settings
from mujoco_judge.stored import judge_stored, simulated
from object_models import ObjectLibrary

CALIBRATION_SET = Path("results/mujoco/calibration_grasps.jsonl")
# The contact settings tried: the cone with its impratio, the contact's time constant (s; at
# least two 2 ms steps) and condim (3: sliding friction only, 4: with torsional friction).
GRID = [{"cone": cone, "impratio": impratio, "solref": [timeconst, 1.0], "condim": condim}
        for cone, impratio in (("pyramidal", 1.0), ("elliptic", 1.0), ("elliptic", 10.0))
        for timeconst in (0.004, 0.01, 0.02) for condim in (3, 4)]


def build_set(path: Path, ids: list[str], methods: list[str], per_object: int, seed: int) -> list[dict]:
    """The calibration set's records, computing (and appending) those of objects not yet in ``path``."""
    library, hand, config = ObjectLibrary.default(), HandSpec.load(), load_station_config()
    done = {r["object_id"] for r in read_jsonl(path)} if path.exists() else set()
    path.parent.mkdir(parents=True, exist_ok=True)
    for k, object_id in enumerate(ids):
        if object_id in done:
            continue
        t0 = time.perf_counter()
        asset = library.load(object_id)
        runner = RolloutRunner(hand, asset, config)
        records = []
        for method in methods:
            ranked, _ = propose_grasps(method, asset, hand, config, 64, per_object, seed)
            for index, q in enumerate(ranked.q):
                result = runner.run(q).to_record()
                records.append({"object_id": object_id, "source": asset.source, "category": asset.category,
                                "method": method, "grasp_index": index, "q": result["q"],
                                "success": result["success"], "reason": result["reason"],
                                "displacement": result["displacement"], "cpu_s": result["cpu_s"]})
        append_jsonl(path, records)
        held = sum(r["success"] for r in records)
        print(f"[{k + 1}/{len(ids)}] {object_id}: {held}/{len(records)} held in Drake "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    return read_jsonl(path)


def score_point(point: dict, records: list[dict], assets: dict, hand: HandSpec) -> dict:
    """MuJoCo's verdicts at one grid point against the records' Drake outcomes."""
    settings = dataclasses.replace(load_settings(), **point)
    drake, mujoco_held, cpu = [], [], []
    for object_id, asset in assets.items():
        group = [r for r in records if r["object_id"] == object_id]
        for record, judged in zip(group, judge_stored(hand, asset, group, settings)):
            drake.append(record["success"])
            mujoco_held.append(judged["mujoco_success"])
            cpu.append(judged["mujoco_cpu_s"])
    matrix = confusion(drake, mujoco_held)
    return {"point": point, "kappa": cohen_kappa(matrix), "agreement": float(np.trace(matrix) / matrix.sum()),
            "confusion": matrix.tolist(), "sr_drake": float(np.mean(drake)), "sr_mujoco": float(np.mean(mujoco_held)),
            "cpu_s_per_rollout": float(np.mean(cpu))}


def point_text(score: dict) -> str:
    p = score["point"]
    kappa = "n/a" if score["kappa"] is None else f"{score['kappa']:.3f}"
    return (f"cone {p['cone']:<9} impratio {p['impratio']:<4g} timeconst {p['solref'][0]:<5g} condim {p['condim']}: "
            f"kappa {kappa}, agreement {100 * score['agreement']:.1f}%, SR Drake {100 * score['sr_drake']:.1f}% "
            f"MuJoCo {100 * score['sr_mujoco']:.1f}%, {score['cpu_s_per_rollout']:.3f} core-s per rollout")


def freeze(scores: list[dict], set_path: Path, digest: str, records: list[dict]) -> dict:
    """Writes the best point into the settings file; returns it."""
    order = sorted(range(len(scores)), key=lambda i: (-(scores[i]["kappa"] or -1.0), -scores[i]["agreement"], i))
    best = scores[order[0]]
    values = json.loads(SETTINGS_FILE.read_text())
    values.update(best["point"])
    values["calibration"] = {
        "set": str(set_path), "set_sha256": digest, "grasps": len(records),
        "objects": len({r["object_id"] for r in records}), "chosen": best["point"], "kappa": best["kappa"],
        "grid": [{**s["point"], "kappa": s["kappa"], "agreement": s["agreement"]} for s in scores]}
    SETTINGS_FILE.write_text(json.dumps(values, indent=2) + "\n")
    load_settings()  # the written file must load
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=25, help="first objects of the selection holdout")
    parser.add_argument("--methods", nargs="+", default=["palm-diffusion", "heuristic"])
    parser.add_argument("--grasps-per-object", type=int, default=4, help="grasps per method and object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", type=Path, default=CALIBRATION_SET, help="the calibration set (JSONL)")
    parser.add_argument("--out", type=Path, default=Path("runs/mujoco_calibration"))
    parser.add_argument("--freeze", action="store_true", help="write the best point into the settings file")
    args = parser.parse_args()
    if args.objects < 1 or args.grasps_per_object < 1:
        parser.error(f"--objects {args.objects}, --grasps-per-object {args.grasps_per_object}: each must be >= 1")
    ids = list(shipped_holdout("selection", args.objects))
    records = build_set(args.set, ids, args.methods, args.grasps_per_object, args.seed)
    outside = sorted({r["object_id"] for r in records} - set(ids))
    if outside:
        raise SystemExit(f"{args.set}: objects outside the first {args.objects} of the selection holdout: {outside}")
    digest = hashlib.sha256(args.set.read_bytes()).hexdigest()
    judged = simulated(records)
    print(f"calibration set {args.set} (sha256 {digest[:12]}): {len(records)} grasps on "
          f"{len({r['object_id'] for r in records})} objects, {len(judged)} simulated by protocol v1, "
          f"{sum(r['success'] for r in judged)} held in Drake")
    library, hand = ObjectLibrary.default(), HandSpec.load()
    assets = {i: library.load(i) for i in dict.fromkeys(r["object_id"] for r in judged)}
    grid_path = args.out / "grid.jsonl"
    args.out.mkdir(parents=True, exist_ok=True)
    cached = {json.dumps(s["point"], sort_keys=True): s for s in read_jsonl(grid_path)
              if s["set_sha256"] == digest} if grid_path.exists() else {}
    scores = []
    for point in GRID:
        key = json.dumps(point, sort_keys=True)
        if key not in cached:
            cached[key] = {**score_point(point, judged, assets, hand), "set_sha256": digest}
            append_jsonl(grid_path, [cached[key]])
        scores.append(cached[key])
        print(point_text(cached[key]), flush=True)
    if args.freeze:
        best = freeze(scores, args.set, digest, records)
        print(f"frozen into {SETTINGS_FILE}: {point_text(best)}")


if __name__ == "__main__":
    main()
