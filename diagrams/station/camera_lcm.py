"""Depth cameras over LCM: the hardware station's camera driver and the hand-sim's images.

The messages are Drake's own, as ``ApplyCameraConfig`` publishes them: camera ``<name>`` (a
``CameraConfig`` of ``StationConfig.cameras``) sends ``drake.lcmt_image_array`` on
``DRAKE_RGBD_CAMERA_IMAGES_<name>`` (`camera_channel`), on the hand driver's bus. The station
reads the array's first depth image (``PIXEL_FORMAT_DEPTH``), which must have the camera's
width x height and uint16 (mm) or float32 (m) pixels, zlib-compressed or not, rows
``row_stride`` bytes apart (`depth_from_message`). The station decodes it itself rather than
with Drake's ``LcmImageArrayToImages``, which (1.51) copies just width x height bytes of an
uncompressed image, a quarter of a float32 one; uint16 pixels become m as Drake converts them
(``ConvertDepth16UTo32F``: mm / 1000, 65535 too far, inf).

`AddCameraLcmReceivers` gives the hardware station its cameras: per camera a subscriber to the
channel, a `CameraDepthDecoder`, and the ports of every station camera
(`diagrams.station.cameras.ExportCameraPorts`): ``<name>.depth_image`` and
``<name>.point_cloud``, the cloud in W from the camera's pose X_WC (the config's ``X_PB``, its
calibration). `AddCameraLcmPublishers` gives the hand-sim the camera's side.
`wait_for_camera_image` is how a user of the hardware station asks for a fresh image (e.g.
before it reads a cloud for the pipeline), with a timeout.
"""

from __future__ import annotations

import zlib

import numpy as np
from drake import lcmt_image, lcmt_image_array
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import ConstantValueSource
from pydrake.systems.sensors import (
    CameraConfig,
    ConvertDepth16UTo32F,
    ImageDepth16U,
    ImageDepth32F,
    ImageToLcmImageArrayT,
    PixelType,
)

from diagrams.station.cameras import ExportCameraPorts

CHANNEL_PREFIX = "DRAKE_RGBD_CAMERA_IMAGES_"  # + the camera's name: Drake's ApplyCameraConfig channel
IMAGE_TIMEOUT = 1.0  # s of diagram time `wait_for_camera_image` waits for a new image
POLL_PERIOD = 0.01  # s of diagram time between its looks at the subscriber
DEPTH_PIXELS = {lcmt_image.CHANNEL_TYPE_UINT16: np.uint16, lcmt_image.CHANNEL_TYPE_FLOAT32: np.float32}
DEPTH_COMPRESSIONS = (lcmt_image.COMPRESSION_METHOD_ZLIB, lcmt_image.COMPRESSION_METHOD_NOT_COMPRESSED)


def camera_channel(camera: CameraConfig) -> str:
    """The LCM channel of a camera's images, ``DRAKE_RGBD_CAMERA_IMAGES_<name>``."""
    return CHANNEL_PREFIX + camera.name


def _constant_name(prefix: str, value: int) -> str:
    """The name of ``lcmt_image``'s constant ``<prefix><NAME>`` of that value ("RGBA"), else the number."""
    names = [name for name in dir(lcmt_image) if name.startswith(prefix) and getattr(lcmt_image, name) == value]
    return names[0].removeprefix(prefix) if names else str(value)


def depth_from_message(message: lcmt_image_array, width: int, height: int, channel: str) -> ImageDepth32F | None:
    """The depth image (float32, m) of ``message``, None for the empty message a subscriber
    holds before any has arrived (no images); a ValueError naming ``channel`` where it has no
    depth image (``PIXEL_FORMAT_DEPTH``), or its first one is not ``width`` x ``height``, not
    uint16 or float32, neither zlib-compressed nor uncompressed, or its data is not that
    image's (a row stride shorter than a row, too few or too many bytes, broken zlib)."""
    if message.num_images == 0:
        return None
    where = f"lcmt_image_array on {channel}"
    depth = next((image for image in message.images if image.pixel_format == lcmt_image.PIXEL_FORMAT_DEPTH), None)
    if depth is None:
        formats = ", ".join(_constant_name("PIXEL_FORMAT_", image.pixel_format) for image in message.images)
        raise ValueError(f"{where}: no depth image (pixel formats: {formats}); a station camera sends "
                         f"PIXEL_FORMAT_DEPTH")
    if (depth.width, depth.height) != (width, height):
        raise ValueError(f"{where}: a {depth.width}x{depth.height} depth image; the camera's intrinsics are "
                         f"{width}x{height}")
    if depth.channel_type not in DEPTH_PIXELS:
        raise ValueError(f"{where}: depth pixels of channel type {_constant_name('CHANNEL_TYPE_', depth.channel_type)}"
                         f"; expected UINT16 (mm) or FLOAT32 (m)")
    if depth.compression_method not in DEPTH_COMPRESSIONS:
        method = _constant_name("COMPRESSION_METHOD_", depth.compression_method)
        raise ValueError(f"{where}: depth image compression {method}; expected ZLIB or NOT_COMPRESSED")
    pixel = DEPTH_PIXELS[depth.channel_type]
    row = width * np.dtype(pixel).itemsize
    if depth.row_stride < row:
        raise ValueError(f"{where}: a row stride of {depth.row_stride} bytes; a row of {width} "
                         f"{np.dtype(pixel).name} pixels is {row}")
    data = bytes(depth.data)
    if depth.compression_method == lcmt_image.COMPRESSION_METHOD_ZLIB:
        try:
            data = zlib.decompress(data)
        except zlib.error as error:
            raise ValueError(f"{where}: the depth image's zlib data does not decompress ({error})") from None
    if len(data) != depth.row_stride * height:
        raise ValueError(f"{where}: the depth image holds {len(data)} bytes; {height} rows of "
                         f"{depth.row_stride} bytes are {depth.row_stride * height}")
    pixels = np.frombuffer(data, np.uint8).reshape(height, depth.row_stride)[:, :row].view(pixel)
    if pixel is np.float32:
        image = ImageDepth32F(width, height)
        image.mutable_data[:, :, 0] = pixels
        return image
    in_mm, image = ImageDepth16U(width, height), ImageDepth32F()
    in_mm.mutable_data[:, :, 0] = pixels
    ConvertDepth16UTo32F(in_mm, image)
    return image


class CameraDepthDecoder(LeafSystem):
    """A camera's depth image from its LCM message, decoded where the station can use it.

    .. pydrake_system::

        name: CameraDepthDecoder
        input_ports:
        - lcmt_image_array
        output_ports:
        - depth_image

    ``lcmt_image_array`` is the message as received; ``depth_image`` its depth image in float32
    m (`depth_from_message`). Evaluating ``depth_image`` is a ValueError naming the channel
    where the message is refused (size other than the camera's intrinsics, no depth image,
    other pixels or compression, data not the image's), and one naming the camera and channel
    before any image has arrived.
    """

    def __init__(self, camera: CameraConfig):
        super().__init__()
        intrinsics = camera.MakeCameras()[1].core().intrinsics()
        self._name, self._channel = camera.name, camera_channel(camera)
        self._width, self._height = intrinsics.width(), intrinsics.height()
        self.DeclareAbstractInputPort("lcmt_image_array", AbstractValue.Make(lcmt_image_array()))
        self.DeclareAbstractOutputPort("depth_image", lambda: AbstractValue.Make(ImageDepth32F()), self._calc)

    def _calc(self, context, output):
        message = self.GetInputPort("lcmt_image_array").Eval(context)
        image = depth_from_message(message, self._width, self._height, self._channel)
        if image is None:
            raise ValueError(f"camera '{self._name}': no image has arrived on {self._channel} yet "
                             f"(wait_for_camera_image waits for one)")
        output.set_value(image)


def AddCameraLcmReceivers(builder, cameras: list[CameraConfig], lcm) -> None:
    """The hardware station's cameras on ``lcm`` (see the module doc). Subsystems per camera:
    ``camera_<name>_subscriber`` -> ``camera_<name>_decoder`` (`CameraDepthDecoder`),
    ``camera_<name>_pose`` (X_WC) and ``camera_<name>_to_cloud``."""
    for camera in cameras:
        prefix = f"camera_{camera.name}"
        messages = builder.AddNamedSystem(f"{prefix}_subscriber", LcmSubscriberSystem.Make(
            camera_channel(camera), lcmt_image_array, lcm))
        decoder = builder.AddNamedSystem(f"{prefix}_decoder", CameraDepthDecoder(camera))
        X_WC = builder.AddNamedSystem(f"{prefix}_pose", ConstantValueSource(
            AbstractValue.Make(camera.X_PB.GetDeterministicValue())))
        builder.Connect(messages.get_output_port(), decoder.GetInputPort("lcmt_image_array"))
        ExportCameraPorts(builder, camera, decoder.get_output_port(), X_WC.get_output_port())


def AddCameraLcmPublishers(builder, station, cameras: list[CameraConfig], lcm) -> None:
    """The cameras' side for the hand-sim: each camera's ``<name>.depth_image`` of the
    simulated ``station`` (a subsystem of ``builder``) as Drake's ``lcmt_image_array`` on
    `camera_channel`, every 1 / ``fps`` s from ``capture_offset``, zlib-compressed where
    ``do_compress`` (Drake's default). ``ApplyCameraConfig`` itself needs the builder that
    holds the plant and scene graph, which the station (a diagram built by then) keeps
    inside; unlike it, this sends the float32 image (m) that the station renders, not a
    uint16 one (mm). Subsystems per camera: ``camera_<name>_to_lcm``
    (``ImageToLcmImageArrayT``) -> ``camera_<name>_publisher``."""
    for camera in cameras:
        prefix = f"camera_{camera.name}"
        to_lcm = builder.AddNamedSystem(f"{prefix}_to_lcm", ImageToLcmImageArrayT(do_compress=camera.do_compress))
        depth = to_lcm.DeclareImageInputPort[PixelType.kDepth32F]("depth")
        publisher = builder.AddNamedSystem(f"{prefix}_publisher", LcmPublisherSystem.Make(
            camera_channel(camera), lcmt_image_array, lcm, publish_period=1.0 / camera.fps,
            use_cpp_serializer=True, publish_offset=camera.capture_offset))
        builder.Connect(station.GetOutputPort(f"{camera.name}.depth_image"), depth)
        builder.Connect(to_lcm.image_array_t_msg_output_port(), publisher.get_input_port())


def wait_for_camera_image(simulator, station, camera_name: str, timeout: float = IMAGE_TIMEOUT) -> ImageDepth32F:
    """Advances ``simulator`` (its diagram the hardware ``station`` or one that holds it) until
    the station holds a new image of camera ``camera_name`` (a message whose header utime
    differs from the one held at the call), for at most ``timeout`` s of diagram time, and
    returns the station's ``<name>.depth_image``; ``<name>.point_cloud`` is then that image's
    cloud. The clock is the diagram's, as for the hand's watchdog: on hardware the simulator
    runs at a real-time rate of 1. A TimeoutError naming the camera and its channel where no
    new image has come; the ValueError of `CameraDepthDecoder` where the image is refused."""
    channel, subscriber_name = CHANNEL_PREFIX + camera_name, f"camera_{camera_name}_subscriber"
    if not station.HasSubsystemNamed(subscriber_name):
        raise ValueError(f"wait_for_camera_image: station '{station.get_name()}' has no LCM camera '{camera_name}'")
    subscriber = station.GetSubsystemByName(subscriber_name)
    root = simulator.get_context()
    context = subscriber.GetMyContextFromRoot(root)
    held = subscriber.get_output_port().Eval(context)
    held_utime = held.header.utime if held.num_images else None
    end = root.get_time() + timeout
    while True:
        message = subscriber.get_output_port().Eval(context)
        if message.num_images and message.header.utime != held_utime:
            return station.GetOutputPort(f"{camera_name}.depth_image").Eval(station.GetMyContextFromRoot(root))
        if root.get_time() >= end:
            raise TimeoutError(f"camera '{camera_name}': no new image on {channel} within {timeout:g} s "
                               f"(diagram time)")
        simulator.AdvanceTo(min(end, root.get_time() + POLL_PERIOD))
