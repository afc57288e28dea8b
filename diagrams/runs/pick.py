"""``palmgrasp pick``: the deployable pipeline against whatever hand and camera answer on LCM.

No object model enters: the camera's depth image becomes the cloud (cropped to the workspace, a
box of half-width ``crop_half_width`` around ``crop_center_W``; normals estimated toward the
camera; 1024 points by farthest-point sampling), planned from in the cloud frame K
(`diagrams.station.cameras.cloud_frame`) with the camera's depth image as its free space (the
pipeline's ``object.views``: the hand is kept out of what the camera never saw); the hand
closes at k candidates, the palm brought to each by whoever answers the palm requests
(`diagrams.station.palm_lcm`: a user's arm, or ``palmgrasp hand-sim``), and the refined choice
is executed with the same closer. Stages, each printed with its time: camera, plan (anchors,
sampling, ranking, proxy), verify (k closes), execute. What it did goes to ``out_dir/pick.json``
(the cloud to ``cloud.npz``).

`AddPickPipeline` and `pick` are the two halves (build, run), so one process can hold the
hand-sim and the pick pipeline on one ``memq://`` bus (the tests do); `run_pick` is the command.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem

from diagrams.pipeline.diagram import MakeGraspPipeline
from diagrams.pipeline.palm_placement import RunVerifiedGrasp, verification_end_time
from diagrams.runs.jsonl import write_json
from diagrams.station.camera_lcm import IMAGE_TIMEOUT, wait_for_camera_image
from diagrams.station.cameras import CLOUD_POINTS, cloud_frame, crop_cloud, depth_of_image, depth_view, sample_cloud
from diagrams.station.config import LcmHandDriver, StationConfig, load_station_config
from diagrams.station.hardware import check_lcm_url
from diagrams.station.palm_lcm import PALM_TIMEOUT, LcmPalm
from diagrams.systems.point_cloud import make_point_cloud
from hand_models import HandSpec

PICK_STATION = Path(__file__).parents[1] / "station" / "pick_station.yaml"
MIN_POINTS = CLOUD_POINTS // 4  # a crop with fewer sees too little of an object


@dataclasses.dataclass(frozen=True)
class PickSettings:
    """``verify`` (k) of ``candidates``, ``grasps`` ranked; the sampler's ``seed``; the camera
    (default: the config's first) and the workspace crop (m, in W); the waits, in s."""

    verify: int = 4
    candidates: int = 64
    grasps: int = 8
    seed: int = 0
    camera: str | None = None
    crop_center_W: tuple[float, float, float] = (0.0, 0.5, 0.0)
    crop_half_width: float = 0.15
    image_timeout: float = IMAGE_TIMEOUT
    palm_timeout: float = PALM_TIMEOUT


def AddPickPipeline(builder: DiagramBuilder, config: StationConfig, hand: HandSpec, lcm,
                    settings: PickSettings):
    """The hardware pipeline with verification (``pipeline``) on the bus ``lcm`` (an
    LcmInterfaceSystem in ``builder``), for a config `check_pick_config` accepts."""
    check_pick_config(config, "pick: the station config")
    return builder.AddNamedSystem("pipeline", MakeGraspPipeline(
        config, hand, None, hardware=True, lcm=lcm, num_candidates=settings.candidates, num_grasps=settings.grasps,
        seed=settings.seed, verify=settings.verify))


def check_pick_config(config: StationConfig, source: str) -> None:
    """A ValueError naming ``source`` unless ``config`` has an LCM hand and a camera."""
    if not isinstance(config.hand_driver, LcmHandDriver):
        raise ValueError(f"{source}: its hand_driver must be an !LcmHandDriver (a hand over LCM)")
    if not config.cameras:
        raise ValueError(f"{source}: it has no camera (e.g. {PICK_STATION})")


def pick(simulator: Simulator, pipeline, lcm: DrakeLcm, config: StationConfig, settings: PickSettings,
         out_dir: Path, out=print) -> dict:
    """Runs the pick (see the module doc) with ``pipeline`` in ``simulator``; returns what
    ``pick.json`` holds. A TimeoutError where no camera image or palm answer comes, a
    RuntimeError where the hand's watchdog trips."""
    out_dir.mkdir(parents=True, exist_ok=True)
    root = simulator.get_mutable_context()
    context = pipeline.GetMyMutableContextFromRoot(root)
    camera = _camera(config, settings.camera)
    pipeline.GetInputPort("palm.reached").FixValue(context, [0.0])
    stages = {}

    start = time.perf_counter()
    simulator.Initialize()
    wait_for_camera_image(simulator, pipeline.GetSubsystemByName("station"), camera.name, settings.image_timeout)
    cloud_W = pipeline.GetOutputPort(f"{camera.name}.point_cloud").Eval(context)
    points_W, normals_W = crop_cloud(cloud_W, camera.X_PB.GetDeterministicValue().translation(),
                                     settings.crop_center_W, settings.crop_half_width)
    if len(points_W) < MIN_POINTS:
        raise ValueError(f"camera '{camera.name}': {len(points_W)} points within {settings.crop_half_width:g} m of "
                         f"{list(settings.crop_center_W)} (need {MIN_POINTS}); is the object in view and the crop "
                         f"(--crop-center, --crop-half-width) around it?")
    sampled_W, normals_W = sample_cloud(points_W, normals_W)
    view_W = depth_view(camera, depth_of_image(pipeline.GetOutputPort(f"{camera.name}.depth_image").Eval(context)),
                        RigidTransform(), points_W, sampled_W.mean(axis=0))
    X_WK = cloud_frame(sampled_W, (view_W,))
    view = view_W.moved(X_WK.translation())
    points_K = sampled_W - X_WK.translation()
    pipeline.GetInputPort("object.cloud").FixValue(context, make_point_cloud(points_K, normals_W))
    pipeline.GetInputPort("object.views").FixValue(context, AbstractValue.Make((view,)))
    np.savez(out_dir / "cloud.npz", points_K=points_K, normals_K=normals_W, p_WK=X_WK.translation())
    stages["camera"] = _stage(out, "camera", start,
                              f"{len(points_K)} points in K, p_WK {np.round(X_WK.translation(), 3)}")

    start, cpu = time.perf_counter(), time.process_time()
    to_verify = pipeline.GetOutputPort("grasp.to_verify").Eval(context)
    stages["plan"] = _stage(out, "plan", start, f"{len(to_verify.q)} candidates to verify of {settings.candidates} "
                            f"({time.process_time() - cpu:.2f} core-s)")

    start = time.perf_counter()
    palm = LcmPalm(lcm, X_WK, settings.palm_timeout)
    fault_port = pipeline.GetOutputPort("hand.fault")

    def watchdog() -> str | None:
        fault = fault_port.Eval(context)
        return f"hand watchdog: {fault.reason}" if fault.active else None

    run = RunVerifiedGrasp(simulator, pipeline, palm, root.get_time() + verification_end_time(config, settings.verify),
                           config.protocol.control_period, abort=watchdog)
    signatures = pipeline.GetOutputPort("verification.signatures").Eval(context)
    refined = pipeline.GetOutputPort("grasp.refined").Eval(context)
    executed = np.array(pipeline.GetOutputPort("palm.request").Eval(context)[1:])
    stages["verify and execute"] = _stage(out, "verify and execute", start,
                                          f"{run.trials} trials, {run.sim_s:.2f} s on the hand's clock, palm moves "
                                          f"{sum(palm.seconds):.2f} s")
    report = {
        "settings": dataclasses.asdict(settings), "stages_s": stages, "p_WK": X_WK.translation().tolist(),
        "free_space": {"p_KC": view.X_FC[:3, 3].tolist(), "image": list(view.depth.shape),
                       "shadow_depth": view.shadow_depth},
        "to_verify": {"q": to_verify.q.tolist(), "proxy_score": to_verify.scores.tolist()},
        "signatures": [{"q": s.q.tolist(), "theta": s.theta.tolist(), "pressure": s.pressure.tolist(),
                        "closed_at": s.closed_at} for s in signatures],
        "refined": {"q": refined.q.tolist(), "score": _finite(refined.scores),
                    "details": {name: _finite(values) for name, values in refined.details.items()}},
        "executed": {"q_K": executed.tolist(), "trial": run.trials},
    }
    write_json(out_dir / "pick.json", report)
    out(f"pick: executed the refined grasp 0 (critic {_finite(refined.scores)[0]}); wrote {out_dir / 'pick.json'}")
    return report


def _camera(config: StationConfig, name: str | None):
    """The config's camera ``name`` (None: its first); a ValueError naming the option otherwise."""
    cameras = {camera.name: camera for camera in config.cameras}
    if name is not None and name not in cameras:
        raise ValueError(f"pick --camera {name}: not one of the config's cameras {sorted(cameras)}")
    return cameras[name] if name is not None else config.cameras[0]


def _stage(out, name: str, start: float, what: str) -> float:
    seconds = time.perf_counter() - start
    out(f"pick: {name:<18} {seconds:6.2f} s  {what}", flush=True)
    return seconds


def _finite(values) -> list:
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def run_pick(lcm_url: str | None = None, config: str | None = None, settings: PickSettings | None = None,
             out_dir: Path = Path("pick_out"), out=print) -> dict:
    """``palmgrasp pick``: `AddPickPipeline` on the bus ``lcm_url`` (default: the config's
    hand_driver bus; the config default ``diagrams/station/pick_station.yaml``), at real-time
    rate 1, then `pick`. A ValueError naming the option where the settings or URL are bad."""
    settings = settings if settings is not None else PickSettings()
    if settings.verify < 1 or settings.verify > settings.candidates:
        raise ValueError(f"--verify {settings.verify}: the verification budget k must be 1 to --candidates "
                         f"{settings.candidates}")
    config = load_station_config(PICK_STATION if config is None else config)
    check_pick_config(config, "--config")
    url = lcm_url if lcm_url is not None else config.lcm_buses[config.hand_driver.lcm_bus].lcm_url
    check_lcm_url(url, "--lcm" if lcm_url is not None else f"lcm_buses.{config.hand_driver.lcm_bus}.lcm_url")
    hand = HandSpec.load()
    lcm = DrakeLcm(url)
    builder = DiagramBuilder()
    pipeline = AddPickPipeline(builder, config, hand, builder.AddSystem(LcmInterfaceSystem(lcm)), settings)
    simulator = Simulator(builder.Build())
    simulator.set_target_realtime_rate(1.0)
    out(f"pick: hand and camera on {url}; verify {settings.verify} of {settings.candidates} candidates", flush=True)
    return pick(simulator, pipeline, lcm, config, settings, out_dir, out)
