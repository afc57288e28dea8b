"""Grasps executed under settle-close-hold with a Meshcat recording: per grasp, a replay HTML
(taxels coloured by their settled pressure) and a PNG of the grasp as closed (the end of
closing, before the hold; in the object frame O, as every grasp figure), titled with what the
hold then did. Shared by ``palmgrasp demo`` and ``palmgrasp grasp``; `outcome_line` is the
line they print per grasp."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from pydrake.geometry import StartMeshcat

from diagrams.figures.grasp_png import grasp_figure
from diagrams.figures.taxels import TAXEL_PATH, show_taxels
from diagrams.protocol.outcome import DROPPED, SLIPPED, SUCCESS, length_text
from diagrams.protocol.rollout import RolloutResult, RolloutRunner
from diagrams.station.config import StationConfig
from hand_models import HandSpec, grasp_to_rigid_transform
from hand_models.tactile_layout import TactileLayout
from object_models import ObjectAsset

REPLAY_VIEW = np.array([0.25, -0.25, 0.2])  # m, the replay camera's offset from its target, in W


def poses_W(runner: RolloutRunner, root_context) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """X_WL (4x4) of every hand link and X_WO of the object in a station context."""
    plant = runner.plant
    context = plant.GetMyContextFromRoot(root_context)
    hand_instance = plant.GetModelInstanceByName("hand")
    X_WL = {link: plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(link, hand_instance)).GetAsMatrix4()
            for link in runner.hand.link_names}
    return X_WL, plant.GetFreeBodyPose(context, plant.GetBodyByName("object")).GetAsMatrix4()


class RecordedRollouts:
    """A `RolloutRunner` on one object that records each grasp into Meshcat and writes its files."""

    def __init__(self, hand: HandSpec, asset: ObjectAsset, config: StationConfig):
        self.hand, self.asset = hand, asset
        self.meshcat = StartMeshcat()
        self.runner = RolloutRunner(hand, asset, config, meshcat=self.meshcat)
        self.visualizer = self.runner.station.GetSubsystemByName("meshcat_visualizer")
        self.layout = TactileLayout.from_hand(hand)

    def run(self, index: int, q, out: Path) -> tuple[RolloutResult, dict]:
        """Executes grasp ``index``; writes ``out/grasp_<index>_replay.html`` and, when the hand
        closed, ``out/grasp_<index>_final.png``; returns the result and its file names."""
        self.meshcat.Delete(TAXEL_PATH)
        # Meshcat's default camera is metres away: look at the grasp from 40 cm, between the
        # palm (W's origin) and the object at X_WO = X_OH^-1.
        target = 0.5 * grasp_to_rigid_transform(np.asarray(q, float))[0].inverse().translation()
        self.meshcat.SetCameraPose(target + REPLAY_VIEW, target)
        self.visualizer.DeleteRecording()
        self.visualizer.StartRecording()
        result = self.runner.run(q)
        self.visualizer.StopRecording()
        self.visualizer.PublishRecording()
        files = {}
        if result.signature is not None:  # the hand closed in this run: its settled state is this grasp's
            X_WL, _ = poses_W(self.runner, self.runner.settled_context)
            show_taxels(self.meshcat, self.layout, result.signature.reading, X_WL)
            png = out / f"grasp_{index}_final.png"
            closed_grasp_figure(self.runner, index, result).savefig(png, dpi=110)
            files["png"] = str(png)
        replay = out / f"grasp_{index}_replay.html"
        replay.write_text(self.meshcat.StaticHtml())
        files["replay"] = str(replay)
        return result, files


def closed_grasp_figure(runner: RolloutRunner, index: int, result: RolloutResult) -> Figure:
    """The grasp ``result`` that ``runner`` ran last, drawn as it closed (its settled context:
    the end of closing, before the hold), in O, titled with what the hold then did."""
    if runner.settled_context is None:
        raise ValueError(f"grasp {index}: the hand never closed ({result.outcome.reason}), no closed state to draw")
    X_WL, X_WO = poses_W(runner, runner.settled_context)
    title = f"{runner.asset.id} grasp {index}: closed grasp\nthen in the hold: {outcome_text(result)}"
    return grasp_figure(runner.hand, X_WL, runner.asset, X_WO, title)


def outcome_text(result: RolloutResult) -> str:
    """What happened to a grasp, for a person: the reason, then how far the object moved (a
    drop: when contact was lost), or the reason's detail for a grasp that was not held."""
    outcome = result.outcome
    moved = f"moved {length_text(outcome.displacement)} over the hold"
    if outcome.reason == SUCCESS:
        return f"success, held: {moved}"
    if outcome.reason == SLIPPED:
        return f"slipped: {moved}, still touching"
    if outcome.reason == DROPPED:
        return f"dropped: {outcome.detail or moved}"
    return outcome.reason + (f": {outcome.detail}" if outcome.detail else "")


def outcome_line(index: int, result: RolloutResult) -> str:
    """One printed line of an executed grasp: `outcome_text`, the penetration at q of a
    simulated grasp and the cost, e.g. ``grasp 1: dropped: contact lost 0.194 s into the hold
    (displacement 66.9 mm then; 17.2 m after the 2 s hold); penetration 0.0 mm at q (0.26 core-s)``."""
    penetration = (f"; penetration {1e3 * result.penetration:.1f} mm at q"
                   if np.isfinite(result.outcome.displacement) and np.isfinite(result.penetration) else "")
    return f"grasp {index}: {outcome_text(result)}{penetration} ({result.cpu_s:.2f} core-s)"
