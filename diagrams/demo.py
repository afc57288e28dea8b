"""``palmgrasp demo``: a grasp method (default: the palm-anchored diffusion generator with the
shipped weights) on the bundled default object, executed under
settle-close-hold. Writes, per grasp, a Meshcat HTML replay (with the taxels coloured by
their settled pressure) and a PNG of the closed grasp, and ``tactile.png``: the settled
tactile signatures of all grasps in the style of the paper's Fig. 6, and ``anchors.png``:
the object's palm-anchor field predicted by the shipped Where2Grasp weights (Fig. 1)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from pydrake.geometry import StartMeshcat

from diagrams.figures.anchors import render_asset_anchors
from diagrams.figures.grasp_png import render_grasp_png
from diagrams.figures.tactile import render_tactile_png
from diagrams.figures.taxels import TAXEL_PATH, show_taxels
from diagrams.runs.propose import propose_grasps
from diagrams.runs.rollout import RolloutRunner
from diagrams.station.config import load_station_config
from hand_models import HandSpec
from hand_models.tactile_layout import TactileLayout
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary


def poses_W(runner: RolloutRunner, root_context) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """X_WL (4x4) of every hand link and X_WO of the object in a station context."""
    plant = runner.plant
    context = plant.GetMyContextFromRoot(root_context)
    hand_instance = plant.GetModelInstanceByName("hand")
    X_WL = {link: plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(link, hand_instance)).GetAsMatrix4()
            for link in runner.hand.link_names}
    return X_WL, plant.GetFreeBodyPose(context, plant.GetBodyByName("object")).GetAsMatrix4()


DEFAULT_METHOD = "palm-diffusion"


def run_demo(out: Path, object_id: str = DEFAULT_OBJECT_ID, grasps: int = 8, candidates: int = 64,
             seed: int = 0, method: str = DEFAULT_METHOD) -> list[dict]:
    """Runs the demo into ``out`` and returns one record per grasp."""
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    hand, asset = HandSpec.load(), ObjectLibrary.default().load(object_id)
    config = load_station_config()
    ranked, _ = propose_grasps(method, asset, hand, config, candidates, grasps, seed)
    meshcat = StartMeshcat()
    runner = RolloutRunner(hand, asset, config, meshcat=meshcat)
    visualizer = runner.station.GetSubsystemByName("meshcat_visualizer")
    layout = TactileLayout.from_hand(hand)
    records, readings, titles = [], [], []
    for index, q in enumerate(ranked.q):
        meshcat.Delete(TAXEL_PATH)
        visualizer.DeleteRecording()
        visualizer.StartRecording()
        result = runner.run(q)
        visualizer.StopRecording()
        visualizer.PublishRecording()
        record = {"grasp": index, **result.to_record()}
        if runner.settled_context is not None:  # the grasp as closed, before the hold judged it
            X_WL, X_WO = poses_W(runner, runner.settled_context)
            show_taxels(meshcat, layout, result.signature.reading, X_WL)
            png = render_grasp_png(out / f"grasp_{index}_final.png", hand, X_WL, asset, X_WO,
                                   title=f"{object_id} grasp {index} after closing: {result.outcome.reason} "
                                         f"in the hold (moved {1e3 * result.outcome.displacement:.1f} mm)")
            record["png"] = str(png)
            readings.append(result.signature.reading)
            titles.append(f"grasp {index}: {result.outcome.reason}")
        replay = out / f"grasp_{index}_replay.html"
        replay.write_text(meshcat.StaticHtml())
        record["replay"] = str(replay)
        records.append(record)
        print(f"grasp {index}: {result.outcome.reason:<11} displacement "
              f"{1e3 * np.nan_to_num(result.outcome.displacement):6.1f} mm  penetration "
              f"{1e3 * np.nan_to_num(result.penetration):4.1f} mm  ({result.cpu_s:.2f} core-s)")
    if readings:
        render_tactile_png(out / "tactile.png", layout, readings, titles)
    render_asset_anchors(out / "anchors.png", [asset], seed=seed)
    successes = sum(r["success"] for r in records)
    print(f"{object_id}, {method}: {successes}/{len(records)} grasps held; replays and PNGs in {out} "
          f"({time.perf_counter() - start:.0f} s)")
    return records
