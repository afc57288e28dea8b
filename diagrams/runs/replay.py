"""Grasps executed under settle-close-hold with a Meshcat recording: per grasp, a replay HTML
(taxels coloured by their settled pressure) and a PNG of the grasp as closed, before the hold
judged it. Shared by ``palmgrasp demo`` and ``palmgrasp grasp``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import StartMeshcat

from diagrams.figures.grasp_png import render_grasp_png
from diagrams.figures.taxels import TAXEL_PATH, show_taxels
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
            X_WL, X_WO = poses_W(self.runner, self.runner.settled_context)
            show_taxels(self.meshcat, self.layout, result.signature.reading, X_WL)
            png = render_grasp_png(out / f"grasp_{index}_final.png", self.hand, X_WL, self.asset, X_WO,
                                   title=f"{self.asset.id} grasp {index} after closing: {result.outcome.reason} "
                                         f"in the hold (moved {1e3 * result.outcome.displacement:.1f} mm)")
            files["png"] = str(png)
        replay = out / f"grasp_{index}_replay.html"
        replay.write_text(self.meshcat.StaticHtml())
        files["replay"] = str(replay)
        return result, files


def outcome_line(index: int, result: RolloutResult) -> str:
    """One printed line of an executed grasp."""
    return (f"grasp {index}: {result.outcome.reason:<11} displacement "
            f"{1e3 * np.nan_to_num(result.outcome.displacement):6.1f} mm  penetration "
            f"{1e3 * np.nan_to_num(result.penetration):4.1f} mm  ({result.cpu_s:.2f} core-s)")
