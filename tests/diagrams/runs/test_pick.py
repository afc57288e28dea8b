"""diagrams/runs/pick.py: the deployable pipeline against a hand and camera on LCM, with
``palmgrasp hand-sim`` standing in for both and for the arm (palm requests), in one process
over memq:// and in two over udpm://."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
from drake import lcmt_allegro_status
from pydrake.lcm import DrakeLcm, DrakeLcmParams
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem

from diagrams.runs.pick import PICK_STATION, AddPickPipeline, PickSettings, pick, run_pick
from diagrams.station.config import load_station_config
from diagrams.station.hand_sim import MakeHandSim, object_pose_at
from diagrams.station.hardware import lcm_url_problem
from diagrams.station.palm_lcm import PALM_REQUEST_CHANNEL, HandSimPalm, palm_message

SETTINGS = PickSettings(verify=2, candidates=16, grasps=4)


def _rig(hand, can, settings=SETTINGS, stop_status_after=None):
    """Hand-sim (the can at the pick workspace) and the pick pipeline on one memq:// bus."""
    config = dataclasses.replace(load_station_config(PICK_STATION),
                                 lcm_buses={"default": DrakeLcmParams(lcm_url="memq://")})
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    bus = builder.AddSystem(LcmInterfaceSystem(lcm))
    X_WO0 = object_pose_at(can, settings.crop_center_W)
    hand_sim = builder.AddNamedSystem("hand_sim", MakeHandSim(config, hand, can, lcm=bus, X_WO=X_WO0))
    pipeline = AddPickPipeline(builder, config, hand, bus, settings)
    simulator = Simulator(builder.Build())
    palm = HandSimPalm(hand_sim, lcm, X_WO0, hand.num_joints, context=simulator.get_mutable_context())
    return config, lcm, simulator, pipeline, palm


@pytest.fixture(scope="module")
def picked(hand, can, tmp_path_factory):
    config, lcm, simulator, pipeline, palm = _rig(hand, can)
    out_dir = tmp_path_factory.mktemp("pick")
    report = pick(simulator, pipeline, lcm, config, SETTINGS, out_dir, out=lambda *a, **k: None)
    return report, out_dir, palm, lcm


def test_pick_verifies_k_candidates_and_executes_one_over_memq(picked):
    report, out_dir, palm, _ = picked
    assert len(report["signatures"]) == SETTINGS.verify and report["executed"]["trial"] == SETTINGS.verify + 1
    assert [d.trial for d in palm.palm.drift] == [1, 2, 3]  # the hand-sim moved the palm for every trial
    pressures = np.array([s["pressure"] for s in report["signatures"]])
    assert pressures.shape == (SETTINGS.verify, 424) and pressures.max() > 0  # the hand felt the object
    assert json.loads((out_dir / "pick.json").read_text())["executed"] == report["executed"]
    assert np.load(out_dir / "cloud.npz")["points_K"].shape == (1024, 3)
    assert set(report["stages_s"]) == {"camera", "plan", "verify and execute"}


def test_the_cloud_is_the_cameras_view_of_the_object(picked, can):
    """K is at the centroid of what the camera saw: the can's visible side, within its extent."""
    report, out_dir, _, _ = picked
    p_WK = np.array(report["p_WK"])
    extent = np.ptp(can.points_O, axis=0).max()
    assert np.linalg.norm(p_WK - np.array(SETTINGS.crop_center_W)) < extent
    assert np.ptp(np.load(out_dir / "cloud.npz")["points_K"], axis=0).max() < 1.5 * extent


def test_the_cameras_depth_image_is_the_plans_free_space(picked, can):
    """The pipeline's object.views holds the camera's view in K: at the camera's place, its whole
    image, and the can's assumed thickness no more than its largest extent."""
    report, _, _, _ = picked
    free_space = report["free_space"]
    camera = load_station_config(PICK_STATION).cameras[0]
    p_WC = camera.X_PB.GetDeterministicValue().translation()
    np.testing.assert_allclose(np.array(free_space["p_KC"]) + report["p_WK"], p_WC, atol=1e-9)
    assert free_space["image"] == [camera.height, camera.width]
    assert 0.02 < free_space["shadow_depth"] <= np.ptp(can.points_O, axis=0).max()


def test_a_hand_sim_serves_one_pick_and_refuses_a_second_ones_first_trial(picked, hand):
    """A second pick starts again at trial 1; the hand-sim's world is where the first left it,
    so it answers nothing and records the trial (``palmgrasp hand-sim`` prints why)."""
    report, _, palm, lcm = picked
    X_WH = RigidTransform(np.array(report["p_WK"]))
    lcm.Publish(PALM_REQUEST_CHANNEL, palm_message(1, X_WH, np.zeros(hand.num_joints)).encode())
    lcm.HandleSubscriptions(0)
    assert palm.refused == [1] and palm.answered == SETTINGS.verify + 1
    assert [d.trial for d in palm.palm.drift] == [1, 2, 3]  # the world was not moved again


def test_the_watchdog_trip_stops_a_pick_whose_hand_stops_answering(hand, can, tmp_path):
    config, lcm, simulator, pipeline, palm = _rig(hand, can)
    hand_sim = simulator.get_system().GetSubsystemByName("hand_sim")
    publisher = hand_sim.GetSubsystemByName("status_publisher")
    original = palm.answer

    def answer_then_fall_silent(root_context):
        done = original(root_context)
        if palm.palm.drift[-1].trial == 2:  # mid-verification: the hand's status goes silent (empty)
            publisher.get_input_port().FixValue(publisher.GetMyMutableContextFromRoot(root_context),
                                                lcmt_allegro_status())
        return done
    palm.answer = answer_then_fall_silent
    with pytest.raises(RuntimeError, match="watchdog"):
        pick(simulator, pipeline, lcm, config, SETTINGS, tmp_path, out=lambda *a, **k: None)


@pytest.mark.parametrize("settings, words", [
    (PickSettings(verify=0), "--verify 0"),
    (PickSettings(verify=65), "--verify 65"),
])
def test_bad_pick_settings_are_named(settings, words, tmp_path):
    with pytest.raises(ValueError, match=words):
        run_pick("memq://", settings=settings, out_dir=tmp_path)


UDPM = "udpm://239.255.76.67:7669?ttl=0"


@pytest.mark.realtime
@pytest.mark.skipif(lcm_url_problem(UDPM) is not None, reason=f"no multicast here: {lcm_url_problem(UDPM)}")
def test_pick_drives_a_hand_sim_in_another_process_over_udpm(tmp_path):
    """Two real-time processes on two cores: the watchdog waits 1 s (not 0.1) so that a slow
    moment of the other process is not a fault; the trip itself is tested over memq://."""
    config = tmp_path / "pick_station.yaml"
    config.write_text(PICK_STATION.read_text().replace("hand_driver: !LcmHandDriver {}",
                                                       "hand_driver: !LcmHandDriver {status_timeout: 1.0}"))
    hand_sim = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "hand-sim", "--config", str(PICK_STATION), "--lcm", UDPM,
         "--object-at", *map(str, SETTINGS.crop_center_W), "--duration", "60"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        report = run_pick(UDPM, str(config), dataclasses.replace(SETTINGS, verify=1, image_timeout=20.0),
                          tmp_path / "out", out=lambda *a, **k: None)
    finally:
        hand_sim.terminate()
        log = hand_sim.communicate(timeout=30)[0]
    assert report["executed"]["trial"] == 2, log
    assert "palm at trial 2" in log


def test_an_unknown_camera_is_named(hand, can, tmp_path):
    config, lcm, simulator, pipeline, _ = _rig(hand, can)
    with pytest.raises(ValueError, match="--camera nope"):
        pick(simulator, pipeline, lcm, config, dataclasses.replace(SETTINGS, camera="nope"), tmp_path)


def test_a_config_without_an_lcm_hand_or_a_camera_is_named(tmp_path):
    config = tmp_path / "no_camera.yaml"
    config.write_text("hand_driver: !LcmHandDriver {}\n")
    with pytest.raises(ValueError, match="--config: it has no camera"):
        run_pick("memq://", str(config), out_dir=tmp_path)
    with pytest.raises(ValueError, match="--config: its hand_driver must be an !LcmHandDriver"):
        run_pick("memq://", str(PICK_STATION.parent / "camera_station.yaml"), out_dir=tmp_path)
