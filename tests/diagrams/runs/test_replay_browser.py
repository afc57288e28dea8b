"""diagrams/runs/replay.py: the line printed per grasp reads as a sentence (a drop says when
contact was lost), the PNG shows the grasp as it closed, in O, and a Meshcat replay opens in a
real browser and draws the hand and the object (headless Chromium with software WebGL, from
Debian's ``chromium`` package; skipped where it is absent)."""

import shutil
import subprocess

import numpy as np
import pytest
from matplotlib.image import imread

from diagrams.protocol.outcome import PENETRATION, SUCCESS, GraspOutcome, dropped
from diagrams.protocol.rollout import RolloutResult
from diagrams.runs.replay import RecordedRollouts, closed_grasp_figure, outcome_line
from diagrams.station.config import load_station_config
from diagrams.station.station import OBJECT_COLOR

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get "
                                                             "install chromium), so no browser can open the replay")
HAND_SKIN = np.array([0.93, 0.76, 0.62])  # hand_models/palmhand.urdf's proximal_skin


def screenshot(html, png, seconds=20):
    """A 900x700 PNG of ``html`` as headless Chromium draws it (WebGL on SwiftShader)."""
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu-sandbox", "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader", "--hide-scrollbars", "--window-size=900,700",
                    f"--virtual-time-budget={seconds * 1000}", f"--screenshot={png}", f"file://{html}"],
                   check=True, capture_output=True, timeout=120)
    return imread(png)[..., :3]


def share_near(image, rgb, tolerance=0.12):
    """The share of pixels within ``tolerance`` of the hue of ``rgb`` (any shading)."""
    pixels = image.reshape(-1, 3)
    brightness = pixels.sum(axis=1, keepdims=True) / max(rgb.sum(), 1e-9)
    return float(np.mean(np.linalg.norm(pixels - brightness * rgb, axis=1) < tolerance * brightness[:, 0]))


def test_the_line_of_a_drop_says_when_contact_was_lost():
    result = RolloutResult(np.zeros(29), dropped(18.3833, 0.31, 0.0204, 2.0), 0.0, cpu_s=0.26)
    assert outcome_line(1, result) == ("grasp 1: dropped: contact lost 0.310 s into the hold (displacement 20.4 mm "
                                       "then; 18.4 m after the 2 s hold); penetration 0.0 mm at q (0.26 core-s)")


def test_the_lines_of_a_held_and_a_prechecked_grasp():
    held = RolloutResult(np.zeros(29), GraspOutcome(True, SUCCESS, 0.0023), 0.0004, cpu_s=0.74)
    assert outcome_line(0, held) == "grasp 0: success, held: moved 2.3 mm over the hold; penetration 0.4 mm at q " \
                                    "(0.74 core-s)"
    inside = RolloutResult(np.zeros(29), GraspOutcome(False, PENETRATION, detail="penetration 7.1 mm at q"), 0.0071)
    assert outcome_line(2, inside) == "grasp 2: penetration: penetration 7.1 mm at q (0.00 core-s)"


def test_the_png_shows_the_grasp_as_closed_in_O(can, can_runner, grasp_at):
    q = grasp_at([0.0, 0.0, 0.25])  # never touched: the can falls 19.6 m in the hold
    result = can_runner.run(q)
    figure = closed_grasp_figure(can_runner, 0, result)
    title = figure._suptitle.get_text().split("\n")
    assert title[0] == f"{can.id} grasp 0: closed grasp (frame O)"
    assert title[1] == f"then in the hold: dropped: {result.outcome.detail}" and "19.6 m" in title[1]
    # Drawn as closed: the can at O's origin, the palm 25 cm from it (after the hold it would be 19.6 m).
    for axes in figure.axes:
        for lower, upper in (axes.get_xlim(), axes.get_ylim(), axes.get_zlim()):
            assert upper - lower < 0.5 and lower < 0.0 < upper


@needs_chromium
def test_a_replay_draws_the_hand_and_the_object(tmp_path, hand, can, grasp_at):
    rollouts = RecordedRollouts(hand, can, load_station_config())
    _, files = rollouts.run(0, grasp_at([0.0, 0.0, 0.09]), tmp_path)
    image = screenshot(files["replay"], tmp_path / "replay.png")
    assert share_near(image, OBJECT_COLOR[:3]) > 0.002 and share_near(image, HAND_SKIN) > 0.002
    blank = tmp_path / "blank.html"  # the same page without its scene commands draws neither
    blank.write_text("<html><body style='background:#fff'></body></html>")
    empty = screenshot(blank, tmp_path / "blank.png", seconds=2)
    assert share_near(empty, OBJECT_COLOR[:3]) < 1e-4 and share_near(empty, HAND_SKIN) < 1e-4
