"""A Meshcat replay opens in a real browser and draws the hand and the object (headless
Chromium with software WebGL, from Debian's ``chromium`` package; skipped where it is absent)."""

import shutil
import subprocess

import numpy as np
import pytest
from matplotlib.image import imread

from diagrams.runs.replay import RecordedRollouts
from diagrams.station.config import load_station_config
from diagrams.station.station import OBJECT_COLOR

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get "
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


def test_a_replay_draws_the_hand_and_the_object(tmp_path, hand, can, grasp_at):
    rollouts = RecordedRollouts(hand, can, load_station_config())
    _, files = rollouts.run(0, grasp_at([0.0, 0.0, 0.09]), tmp_path)
    image = screenshot(files["replay"], tmp_path / "replay.png")
    assert share_near(image, OBJECT_COLOR[:3]) > 0.002 and share_near(image, HAND_SKIN) > 0.002
    blank = tmp_path / "blank.html"  # the same page without its scene commands draws neither
    blank.write_text("<html><body style='background:#fff'></body></html>")
    empty = screenshot(blank, tmp_path / "blank.png", seconds=2)
    assert share_near(empty, OBJECT_COLOR[:3]) < 1e-4 and share_near(empty, HAND_SKIN) < 1e-4
