"""Depth cameras over LCM (``diagrams/station/camera_lcm.py``): the hand-sim's images drive the
hardware station's camera ports; bad messages and a silent camera are errors naming them."""

import copy
import dataclasses
import re
import zlib

import numpy as np
import pytest
from drake import lcmt_image, lcmt_image_array
from pydrake.geometry import Box
from pydrake.lcm import DrakeLcm, DrakeLcmParams
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.sensors import ApplyCameraConfig

from diagrams.station.camera_lcm import camera_channel, wait_for_camera_image
from diagrams.station.cameras import object_pose_for_view
from diagrams.station.config import LcmHandDriver, load_station_config
from diagrams.station.hand_sim import MakeHandSim
from diagrams.station.station import MakeGraspStation

CAMERA_STATION = "diagrams/station/camera_station.yaml"
CHANNEL = "DRAKE_RGBD_CAMERA_IMAGES_camera0"


@pytest.fixture(scope="module")
def config():
    """camera_station.yaml's 640x480 depth camera, with the hand over memq://."""
    return dataclasses.replace(load_station_config(CAMERA_STATION), hand_driver=LcmHandDriver(),
                               lcm_buses={"default": DrakeLcmParams(lcm_url="memq://")})


def hardware_rig(config, hand, asset=None, X_WO=None, add_camera=None):
    """The hardware station (and, given ``asset``, a hand-sim with the object at ``X_WO``; and
    whatever ``add_camera(builder, lcm)`` adds) on one memq:// bus; returns (simulator, station,
    hand-sim or None, the bus)."""
    builder = DiagramBuilder()
    bus = DrakeLcm("memq://")
    lcm = builder.AddSystem(LcmInterfaceSystem(bus))
    hand_sim = None if asset is None else builder.AddSystem(MakeHandSim(config, hand, asset, lcm=lcm, X_WO=X_WO))
    if add_camera is not None:
        add_camera(builder, lcm)
    station = builder.AddSystem(MakeGraspStation(config, hand, hardware=True, lcm=lcm))
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate([hand.open_pose, np.zeros(hand.num_joints)])))
    builder.Connect(desired.get_output_port(), station.GetInputPort("hand.desired_state"))
    return Simulator(builder.Build()), station, hand_sim, bus


def image_message(pixels: np.ndarray, pixel_format=lcmt_image.PIXEL_FORMAT_DEPTH,
                  channel_type=lcmt_image.CHANNEL_TYPE_FLOAT32, compress=True, utime=0,
                  padding=0) -> lcmt_image_array:
    """A one-image lcmt_image_array of ``pixels`` (height, width[, channels]), as a camera sends
    it, each row followed by ``padding`` bytes (in ``row_stride``)."""
    rows = pixels.reshape(pixels.shape[0], -1).view(np.uint8)
    data = np.pad(rows, ((0, 0), (0, padding)), constant_values=0xAB).tobytes()
    image = lcmt_image()
    image.height, image.width = pixels.shape[:2]
    image.row_stride = rows.shape[1] + padding
    image.data = zlib.compress(data) if compress else data
    image.size = len(image.data)
    image.pixel_format, image.channel_type = pixel_format, channel_type
    image.compression_method = (lcmt_image.COMPRESSION_METHOD_ZLIB if compress
                                else lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED)
    message = lcmt_image_array()
    message.header.utime = utime
    message.num_images, message.images = 1, [image]
    return message


def broken(message: lcmt_image_array, **fields) -> lcmt_image_array:
    """``message`` with its image's ``fields`` replaced."""
    for name, value in fields.items():
        setattr(message.images[0], name, value)
    message.images[0].size = len(message.images[0].data)
    return message


def test_the_hardware_station_exports_the_simulated_camera_ports(config, hand, can):
    simulated = MakeGraspStation(load_station_config(CAMERA_STATION), hand, can, tactile=False)
    hardware = MakeGraspStation(config, hand, hardware=True)

    def camera_ports(station):
        names = (station.get_output_port(i).get_name() for i in range(station.num_output_ports()))
        return {name for name in names if name.startswith("camera0.")}

    assert camera_ports(hardware) == camera_ports(simulated) == {"camera0.depth_image", "camera0.point_cloud"}
    assert camera_channel(config.cameras[0]) == CHANNEL


def test_the_hand_sims_images_give_the_hardware_station_the_simulated_cloud(config, hand, can):
    camera = config.cameras[0]
    X_WO = object_pose_for_view(camera.X_PB.GetDeterministicValue(), [1.0, 0.2, 0.4], 0.5)  # the can in view
    simulator, station, hand_sim, _ = hardware_rig(config, hand, can, X_WO)
    depth = wait_for_camera_image(simulator, station, "camera0")
    assert (depth.width(), depth.height()) == (640, 480)
    root = simulator.get_context()
    hardware = station.GetOutputPort("camera0.point_cloud").Eval(station.GetMyContextFromRoot(root)).xyzs()
    simulated = hand_sim.GetOutputPort("camera0.point_cloud").Eval(hand_sim.GetMyContextFromRoot(root)).xyzs()
    seen = np.isfinite(hardware).all(axis=0)
    assert seen.sum() > 5000  # the can's pixels; the rest see nothing (inf)
    assert np.array_equal(seen, np.isfinite(simulated).all(axis=0))
    assert np.abs(hardware[:, seen] - simulated[:, seen]).max() < 1e-6  # m: float32 images, sent losslessly


def test_a_uint16_image_in_mm_gives_its_cloud_in_m_and_a_stale_camera_times_out(config, hand):
    simulator, station, _, bus = hardware_rig(config, hand)
    bus.Publish(CHANNEL, image_message(np.full((480, 640), 500, np.uint16),
                                       channel_type=lcmt_image.CHANNEL_TYPE_UINT16).encode())
    wait_for_camera_image(simulator, station, "camera0")
    cloud = station.GetOutputPort("camera0.point_cloud").Eval(station.GetMyContextFromRoot(simulator.get_context()))
    assert cloud.size() == 640 * 480
    assert np.allclose(cloud.xyzs()[2], -1.5, atol=1e-6)  # 0.5 m along the optical axis, -z of W from z = -1
    with pytest.raises(TimeoutError, match=f"camera 'camera0': no new image on {CHANNEL} within 0.05 s"):
        wait_for_camera_image(simulator, station, "camera0", timeout=0.05)


def test_a_camera_of_drakes_apply_camera_config_is_read(config, hand):
    """Drake's own camera publisher (uint16 mm depth beside an RGBA image) seeing a plate 0.6 m
    in front of the camera, whose top face is at z = -1.595 in W."""
    camera = config.cameras[0]

    def add_camera(builder, lcm):
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        plant.RegisterVisualGeometry(plant.world_body(), RigidTransform([0.0, 0.0, -1.6]), Box(2.0, 2.0, 0.01),
                                     "plate", np.ones(4))
        plant.Finalize()
        with_rgb = copy.copy(camera)
        with_rgb.rgb = True
        ApplyCameraConfig(config=with_rgb, builder=builder, lcm=lcm, plant=plant, scene_graph=scene_graph)

    simulator, station, _, _ = hardware_rig(config, hand, add_camera=add_camera)
    wait_for_camera_image(simulator, station, "camera0")
    cloud = station.GetOutputPort("camera0.point_cloud").Eval(station.GetMyContextFromRoot(simulator.get_context()))
    assert cloud.size() == 640 * 480 and np.allclose(cloud.xyzs()[2], -1.595, atol=1e-3)  # mm steps


@pytest.mark.parametrize("compress, padding", [(False, 0), (False, 16), (True, 16)],
                         ids=["uncompressed", "uncompressed, padded rows", "zlib, padded rows"])
def test_an_image_uncompressed_or_with_padded_rows_reads_as_the_packed_zlib_one(config, hand, compress, padding):
    """uint16 mm with 65535 (Drake's too far) in a corner, and float32 m: the same depth image as
    the packed zlib message of the same pixels, so the same cloud."""
    simulator, station, _, bus = hardware_rig(config, hand)
    in_mm = np.full((480, 640), 500, np.uint16)
    in_mm[:10, :10] = np.iinfo(np.uint16).max
    in_m = np.linspace(0.3, 0.9, 480 * 640, dtype=np.float32).reshape(480, 640)
    utime = 0
    for pixels, channel_type in ((in_mm, lcmt_image.CHANNEL_TYPE_UINT16), (in_m, lcmt_image.CHANNEL_TYPE_FLOAT32)):
        images = []
        for zlib_compressed, pad in ((True, 0), (compress, padding)):
            utime += 1
            bus.Publish(CHANNEL, image_message(pixels, channel_type=channel_type, compress=zlib_compressed,
                                               padding=pad, utime=utime).encode())
            images.append(wait_for_camera_image(simulator, station, "camera0").data[:, :, 0].copy())
        assert np.array_equal(images[0], images[1])
        if channel_type == lcmt_image.CHANNEL_TYPE_UINT16:  # m as Drake converts mm: 65535 too far, inf
            assert np.isinf(images[1][:10, :10]).all() and np.isinf(images[1]).sum() == 100
            assert np.all(images[1][10:] == np.float32(0.5))
    assert np.array_equal(images[1], in_m)
    cloud = station.GetOutputPort("camera0.point_cloud").Eval(station.GetMyContextFromRoot(simulator.get_context()))
    assert np.allclose(np.sort(cloud.xyzs()[2]), np.sort(-1.0 - in_m.ravel()), atol=1e-6)


@pytest.mark.parametrize("message, problem", [
    (image_message(np.ones((240, 320), np.float32)), "a 320x240 depth image; the camera's intrinsics are 640x480"),
    (image_message(np.zeros((480, 640, 4), np.uint8), lcmt_image.PIXEL_FORMAT_RGBA, lcmt_image.CHANNEL_TYPE_UINT8),
     "no depth image (pixel formats: RGBA)"),
    (image_message(np.ones((480, 640), np.float64), channel_type=lcmt_image.CHANNEL_TYPE_FLOAT64),
     "depth pixels of channel type FLOAT64; expected UINT16 (mm) or FLOAT32 (m)"),
    (broken(image_message(np.ones((480, 640), np.float32)), compression_method=lcmt_image.COMPRESSION_METHOD_JPEG),
     "depth image compression JPEG; expected ZLIB or NOT_COMPRESSED"),
    (broken(image_message(np.ones((480, 640), np.float32)), row_stride=640),
     "a row stride of 640 bytes; a row of 640 float32 pixels is 2560"),
    (broken(image_message(np.ones((480, 640), np.uint16), channel_type=lcmt_image.CHANNEL_TYPE_UINT16,
                          compress=False), data=bytes(640 * 2 * 479)),
     "the depth image holds 613120 bytes; 480 rows of 1280 bytes are 614400"),
    (broken(image_message(np.ones((480, 640), np.float32)), data=b"not zlib"),
     "the depth image's zlib data does not decompress"),
], ids=["wrong size", "color", "float64", "jpeg", "short row stride", "truncated", "broken zlib"])
def test_a_bad_camera_message_is_an_error_naming_the_channel(config, hand, message, problem):
    simulator, station, _, bus = hardware_rig(config, hand)
    bus.Publish(CHANNEL, message.encode())
    with pytest.raises(ValueError, match=re.escape(f"lcmt_image_array on {CHANNEL}: {problem}")):
        wait_for_camera_image(simulator, station, "camera0")


def test_no_image_is_an_error_naming_the_camera_and_channel(config, hand):
    simulator, station, _, _ = hardware_rig(config, hand)
    context = station.GetMyContextFromRoot(simulator.get_context())
    with pytest.raises(ValueError, match=f"camera 'camera0': no image has arrived on {CHANNEL} yet"):
        station.GetOutputPort("camera0.point_cloud").Eval(context)
    with pytest.raises(TimeoutError, match=f"camera 'camera0': no new image on {CHANNEL} within 0.2 s"):
        wait_for_camera_image(simulator, station, "camera0", timeout=0.2)
    assert simulator.get_context().get_time() == pytest.approx(0.2)
    with pytest.raises(ValueError, match="has no LCM camera 'camera9'"):
        wait_for_camera_image(simulator, station, "camera9")
