"""``palmgrasp demo``: the default method (the full pipeline, `tactile-refined`) beside the best
method from a cloud alone (`palm-diffusion`) on the bundled default object, with the shipped
weights, executed under settle-close-hold, and the comparison printed.

Per method, in ``out/<method>/``: a Meshcat HTML replay of each grasp (with the taxels coloured
by their settled pressure), a PNG of each closed grasp, and ``tactile.png``, the settled tactile
signatures of all grasps in the style of the paper's Fig. 6; in ``out/``, ``anchors.png``, the
object's palm-anchor field predicted by the shipped Where2Grasp weights (Fig. 1)."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from diagrams.figures.anchors import render_asset_anchors
from diagrams.figures.tactile import render_tactile_png
from diagrams.methods.registry import DEFAULT_CLOUD_METHOD, DEFAULT_METHOD
from diagrams.runs.propose import propose_with_progress
from diagrams.runs.replay import RecordedRollouts, outcome_line
from diagrams.station.config import load_station_config
from hand_models import HandSpec
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary

COMPARED_METHODS = (DEFAULT_METHOD, DEFAULT_CLOUD_METHOD)


@dataclasses.dataclass(frozen=True)
class DemoRun:
    """One method's demo: its per-grasp records and the core-seconds of its proposal
    (verification included)."""

    method: str
    records: list[dict]
    propose_cpu_s: float

    @property
    def held(self) -> int:
        return sum(r["success"] for r in self.records)


def run_demo(out: Path, object_id: str = DEFAULT_OBJECT_ID, grasps: int = 8, candidates: int = 64,
             seed: int = 0, methods: tuple[str, ...] = COMPARED_METHODS) -> list[DemoRun]:
    """Runs each method's demo into ``out/<method>/`` and prints the comparison."""
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    hand, asset = HandSpec.load(), ObjectLibrary.default().load(object_id)
    config = load_station_config()
    runs = [_run_method(method, hand, asset, config, out / method, grasps, candidates, seed) for method in methods]
    render_asset_anchors(out / "anchors.png", [asset], seed=seed)
    print(comparison(object_id, runs))
    print(f"replays and PNGs in {out}/<method>/, the anchor field in {out / 'anchors.png'} "
          f"({time.perf_counter() - start:.0f} s)")
    return runs


def _run_method(method: str, hand: HandSpec, asset, config, out: Path, grasps: int, candidates: int,
                seed: int) -> DemoRun:
    out.mkdir(parents=True, exist_ok=True)
    print(f"{method}: proposing {grasps} of {candidates} candidates ...", flush=True)
    cpu0 = time.process_time()
    ranked, _ = propose_with_progress(method, asset, hand, config, candidates, grasps, seed)
    propose_cpu_s = time.process_time() - cpu0
    rollouts = RecordedRollouts(hand, asset, config)
    records, readings, titles = [], [], []
    for index, q in enumerate(ranked.q):
        result, files = rollouts.run(index, q, out)
        records.append({"grasp": index, **result.to_record(), **files})
        if result.signature is not None:
            readings.append(result.signature.reading)
            titles.append(f"grasp {index}: {result.outcome.reason}")
        print(f"  {outcome_line(index, result)}")
    if readings:
        render_tactile_png(out / "tactile.png", rollouts.layout, readings, titles)
    return DemoRun(method, records, propose_cpu_s)


def comparison(object_id: str, runs: list[DemoRun]) -> str:
    """The methods side by side: grasps held, the median displacement of the held ones, and
    the core-seconds of the proposal."""
    lines = [f"{object_id}: {'method':<22}{'held':>8}{'median held displacement':>27}{'propose core-s':>16}"]
    for run in runs:
        held = sorted(r["displacement"] for r in run.records if r["success"])
        median = f"{1e3 * held[len(held) // 2]:.1f} mm" if held else "-"
        lines.append(f"{'':<{len(object_id) + 2}}{run.method:<22}{f'{run.held}/{len(run.records)}':>8}"
                     f"{median:>27}{run.propose_cpu_s:>16.1f}")
    return "\n".join(lines)
