"""``palmgrasp demo``: a grasp method (default: the palm-anchored diffusion generator with the
shipped weights) on the bundled default object, executed under
settle-close-hold. Writes, per grasp, a Meshcat HTML replay (with the taxels coloured by
their settled pressure) and a PNG of the closed grasp, and ``tactile.png``: the settled
tactile signatures of all grasps in the style of the paper's Fig. 6, and ``anchors.png``:
the object's palm-anchor field predicted by the shipped Where2Grasp weights (Fig. 1)."""

from __future__ import annotations

import time
from pathlib import Path

from diagrams.figures.anchors import render_asset_anchors
from diagrams.figures.tactile import render_tactile_png
from diagrams.methods.registry import DEFAULT_METHOD
from diagrams.runs.propose import propose_grasps
from diagrams.runs.replay import RecordedRollouts, outcome_line
from diagrams.station.config import load_station_config
from hand_models import HandSpec
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary


def run_demo(out: Path, object_id: str = DEFAULT_OBJECT_ID, grasps: int = 8, candidates: int = 64,
             seed: int = 0, method: str = DEFAULT_METHOD) -> list[dict]:
    """Runs the demo into ``out`` and returns one record per grasp."""
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    hand, asset = HandSpec.load(), ObjectLibrary.default().load(object_id)
    config = load_station_config()
    ranked, _ = propose_grasps(method, asset, hand, config, candidates, grasps, seed)
    rollouts = RecordedRollouts(hand, asset, config)
    records, readings, titles = [], [], []
    for index, q in enumerate(ranked.q):
        result, files = rollouts.run(index, q, out)
        records.append({"grasp": index, **result.to_record(), **files})
        if result.signature is not None:
            readings.append(result.signature.reading)
            titles.append(f"grasp {index}: {result.outcome.reason}")
        print(outcome_line(index, result))
    if readings:
        render_tactile_png(out / "tactile.png", rollouts.layout, readings, titles)
    render_asset_anchors(out / "anchors.png", [asset], seed=seed)
    successes = sum(r["success"] for r in records)
    print(f"{object_id}, {method}: {successes}/{len(records)} grasps held; replays and PNGs in {out} "
          f"({time.perf_counter() - start:.0f} s)")
    return records
