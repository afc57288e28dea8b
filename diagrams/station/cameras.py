"""Depth cameras in the simulated station, and a partial cloud of the object from one view.

`AddStationCameras` adds, for each of the config's Drake ``CameraConfig``s (depth on, posed
in the world frame W), a VTK-rendered ``RgbdSensor`` (headless) and a
``DepthImageToPointCloud``, exported as ``<name>.depth_image`` (32-bit float, metres) and
``<name>.point_cloud`` (a Drake ``PointCloud`` in W). Images render only when a port is
evaluated, so cameras cost nothing during a rollout.

`capture_views` presents the object to a camera (the object frame O at ``distance`` along the
camera's optical axis, the camera seeing it from ``direction_O``), renders, crops the cloud to
a box around the object, estimates normals with Drake (`PointCloud.EstimateNormals`), flips
them toward the camera and keeps N points by farthest-point sampling: the partial cloud a real
camera gives, in O, with each view's depth image and camera pose in O for the free-space
test. `cloud_frame` then expresses it in the cloud frame K (see its doc), the
frame grasps are planned in when only a cloud is known.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import torch
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.perception import BaseField, DepthImageToPointCloud, Fields, PointCloud
from pydrake.systems.sensors import CameraConfig, PixelType, RgbdSensor

from learned.points.free_space import VIEW_CENTRE_OFFSET, DepthView, seen_centre, shadow_depth_of
from learned.points.ops import farthest_point_sample

CLOUD_POINTS = 1024
# The camera the partial-view benchmarks and the training views see objects with: protocol v1 plus
# one 640x480 depth camera, the object presented VIEW_DISTANCE in front of it and its cloud cropped
# to a box of half-width VIEW_CROP_RADIUS around it.
CAMERA_STATION = Path(__file__).parent / "camera_station.yaml"
VIEW_DISTANCE, VIEW_CROP_RADIUS = 0.5, 0.25  # m
TABLETOP_ELEVATION = (np.radians(10.0), np.radians(80.0))  # a camera above a table, seen from the object
NORMAL_RADIUS = 0.01  # m, the neighbourhood of Drake's normal estimate
NORMAL_NEIGHBOURS = 30


def check_camera(camera: CameraConfig, source: str) -> None:
    """ValueError naming the camera unless it is a depth camera posed in the world frame."""
    if not camera.depth:
        raise ValueError(f"{source}: camera '{camera.name}': depth is off (the station's cameras are depth cameras)")
    if camera.X_PB.base_frame not in (None, "", "world"):
        raise ValueError(f"{source}: camera '{camera.name}': X_PB.base_frame '{camera.X_PB.base_frame}'; the "
                         f"station's cameras are posed in the world frame")


def AddStationCameras(builder, scene_graph, cameras: list[CameraConfig]) -> None:
    """One RgbdSensor + DepthImageToPointCloud per camera (see the module doc)."""
    for name in sorted({c.renderer_name for c in cameras}):
        if not scene_graph.HasRenderer(name):
            scene_graph.AddRenderer(name, MakeRenderEngineVtk(RenderEngineVtkParams()))
    for camera in cameras:
        _, depth_camera = camera.MakeCameras()
        X_WC = camera.X_PB.GetDeterministicValue()
        sensor = builder.AddNamedSystem(f"camera_{camera.name}", RgbdSensor(
            scene_graph.world_frame_id(), X_WC, depth_camera))
        builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
        ExportCameraPorts(builder, camera, sensor.depth_image_32F_output_port(),
                          sensor.body_pose_in_world_output_port())


def ExportCameraPorts(builder, camera: CameraConfig, depth_image_port, X_WC_port) -> None:
    """A station camera's ports, whatever gives its image: ``camera_<name>_to_cloud`` (a
    ``DepthImageToPointCloud`` with the camera's intrinsics) from ``depth_image_port`` (32-bit
    float, m) and ``X_WC_port`` (the camera's pose in W), and ``<name>.depth_image`` and
    ``<name>.point_cloud`` (in W) exported. The simulated station feeds it an ``RgbdSensor``,
    the hardware station an LCM camera (`diagrams.station.camera_lcm`)."""
    _, depth_camera = camera.MakeCameras()
    to_cloud = builder.AddNamedSystem(f"camera_{camera.name}_to_cloud", DepthImageToPointCloud(
        depth_camera.core().intrinsics(), PixelType.kDepth32F))
    builder.Connect(depth_image_port, to_cloud.depth_image_input_port())
    builder.Connect(X_WC_port, to_cloud.camera_pose_input_port())
    builder.ExportOutput(depth_image_port, f"{camera.name}.depth_image")
    builder.ExportOutput(to_cloud.point_cloud_output_port(), f"{camera.name}.point_cloud")


def tabletop_directions(rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` view directions (count, 3) in O from which a camera above a table sees the
    object: the upper hemisphere of O, elevation uniform in `TABLETOP_ELEVATION`, azimuth uniform."""
    elevation = rng.uniform(*TABLETOP_ELEVATION, size=count)
    azimuth = rng.uniform(0.0, 2.0 * np.pi, size=count)
    return np.column_stack([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                            np.sin(elevation)])


def object_pose_for_view(X_WC: RigidTransform, direction_O: np.ndarray, distance: float) -> RigidTransform:
    """X_WO that puts O's origin ``distance`` in front of camera C (along its +z, the optical
    axis) with C at ``distance * direction_O`` from it, as seen in O."""
    v = np.asarray(direction_O, float) / np.linalg.norm(direction_O)
    z_C = -v  # the optical axis, from the camera to O's origin, in O
    down = np.array([0.0, 0.0, -1.0]) if abs(v[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    y_C = down - (down @ z_C) * z_C  # image rows run down O's -z where they can
    y_C /= np.linalg.norm(y_C)
    R_OC = RotationMatrix(np.column_stack([np.cross(y_C, z_C), y_C, z_C]))
    X_OC = RigidTransform(R_OC, distance * v)
    return X_WC @ X_OC.inverse()


@dataclasses.dataclass(frozen=True)
class PartialCloud:
    """A cloud of the object seen by cameras, in O: points and normals (N, 3), the number of
    points the views gave before sampling, the render + cloud time (s), and each view's depth
    image, intrinsics and camera pose in O (`learned.points.free_space.DepthView`), what the
    free-space test needs."""

    points_O: np.ndarray
    normals_O: np.ndarray
    raw_points: int
    seconds: float
    views: tuple[DepthView, ...] = ()


def estimate_normals(points: np.ndarray, toward: np.ndarray | None = None) -> np.ndarray:
    """Unit normals (N, 3) of a cloud from Drake's estimate, turned toward the point ``toward``
    (a camera) or, without one, away from the cloud's centroid; a point with too few
    neighbours gets a zero normal (which `learned.points.cloud_checks.check_cloud` refuses)."""
    points = np.asarray(points, float)
    cloud = PointCloud(len(points), Fields(BaseField.kXYZs | BaseField.kNormals))
    cloud.mutable_xyzs()[:] = points.T
    cloud.EstimateNormals(NORMAL_RADIUS, NORMAL_NEIGHBOURS)
    normals = np.nan_to_num(cloud.normals().T.copy())
    outward = (np.asarray(toward, float) - points) if toward is not None else (points - points.mean(axis=0))
    normals[np.sum(normals * outward, axis=1) < 0] *= -1
    return normals


def crop_cloud(cloud_W: PointCloud, p_WC: np.ndarray, center_W: np.ndarray,
               crop_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The finite points of a camera's cloud in W within a box of half-width ``crop_radius``
    around ``center_W``, with normals estimated and turned toward the camera at ``p_WC``; points
    whose normal could not be estimated are dropped. Each (N, 3), in W."""
    center_W = np.asarray(center_W, float)
    cropped = cloud_W.Crop(center_W - crop_radius, center_W + crop_radius)
    points_W = cropped.xyzs()[:, np.all(np.isfinite(cropped.xyzs()), axis=0)].T
    if len(points_W) < NORMAL_NEIGHBOURS:
        return np.zeros((0, 3)), np.zeros((0, 3))
    normals_W = estimate_normals(points_W, toward=p_WC)
    keep = np.linalg.norm(normals_W, axis=1) > 0.5
    return points_W[keep], normals_W[keep]


def sample_cloud(points: np.ndarray, normals: np.ndarray, num_points: int = CLOUD_POINTS):
    """``num_points`` of a cloud by farthest-point sampling (drawn with replacement, seeded,
    from a smaller one): (points, normals), each (num_points, 3)."""
    if len(points) > num_points:
        keep = farthest_point_sample(torch.from_numpy(np.asarray(points, float))[None], num_points)[0].numpy()
    else:
        keep = np.random.default_rng(0).choice(len(points), num_points, replace=True)
    return points[keep], normals[keep]


def depth_of_image(depth_image) -> np.ndarray:
    """The depth (H, W) in m of a Drake 32-bit float depth image (as ``<name>.depth_image``
    gives it), copied out of it."""
    return np.array(depth_image.data[..., 0], float)


def depth_view(camera: CameraConfig, depth: np.ndarray, X_FW: RigidTransform, points_W: np.ndarray,
               p_FS: np.ndarray) -> DepthView:
    """The view of station camera ``camera`` for the free-space test, in a frame F: its
    ``depth`` image (H, W) in m (`depth_of_image`), its intrinsics, its pose X_FC = X_FW X_WC,
    the object's assumed thickness from the object's points seen in that image, ``points_W``
    (N, 3) in W (`shadow_depth_of`), and ``p_FS``, the centroid of the cloud sampled from them
    (`sample_cloud`), in F."""
    intrinsics = camera.MakeCameras()[1].core().intrinsics()
    X_WC = camera.X_PB.GetDeterministicValue()
    points_C = X_WC.inverse().multiply(np.asarray(points_W, float).T).T if len(points_W) else np.zeros((1, 3))
    return DepthView(depth, (intrinsics.focal_x(), intrinsics.focal_y(), intrinsics.center_x(), intrinsics.center_y()),
                     (X_FW @ X_WC).GetAsMatrix4(), shadow_depth_of(points_C), np.asarray(p_FS, float))


@dataclasses.dataclass(frozen=True)
class _Shot:
    """One camera's render of the object: its cloud in O (points, normals (N, 3)), what its
    `DepthView` is made of (the camera, its depth (H, W), X_OW, the cloud in W: points and
    normals) and the seconds."""

    points_O: np.ndarray
    normals_O: np.ndarray
    camera: CameraConfig
    depth: np.ndarray
    X_OW: RigidTransform
    points_W: np.ndarray
    normals_W: np.ndarray
    seconds: float

    def sampled_centroid_O(self, num_points: int) -> np.ndarray:
        """The centroid in O of the cloud `sample_cloud` keeps of this render alone."""
        return self.X_OW.multiply(sample_cloud(self.points_W, self.normals_W, num_points)[0].mean(axis=0))

    def view(self, p_OS: np.ndarray) -> DepthView:
        """Its view in O, ``p_OS`` the centroid of the cloud sampled from it."""
        return depth_view(self.camera, self.depth, self.X_OW, self.points_W, p_OS)


def _shoot(station, context, camera: CameraConfig, X_WO: RigidTransform, crop_radius: float,
           X_OM: RigidTransform) -> _Shot:
    """The object presented at X_WO and moved from there by X_OM, rendered by ``camera``,
    cropped around X_WO and expressed in O (see the module doc)."""
    start = time.perf_counter()
    plant = station.GetSubsystemByName("plant")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("object"), X_WO @ X_OM)
    cloud_W = station.GetOutputPort(f"{camera.name}.point_cloud").Eval(context)
    points_W, normals_W = crop_cloud(cloud_W, camera.X_PB.GetDeterministicValue().translation(), X_WO.translation(),
                                     crop_radius)
    X_OW = X_WO.inverse()
    points_O = points_W @ X_OW.rotation().matrix().T + X_OW.translation()
    normals_O = normals_W @ X_OW.rotation().matrix().T
    depth = depth_of_image(station.GetOutputPort(f"{camera.name}.depth_image").Eval(context))
    return _Shot(points_O, normals_O, camera, depth, X_OW, points_W, normals_W, time.perf_counter() - start)


def capture_views(station, context, cameras: list[CameraConfig], directions_O: np.ndarray, distance: float,
                  crop_radius: float, num_points: int = CLOUD_POINTS,
                  X_OM: RigidTransform | None = None) -> PartialCloud:
    """The fused cloud of the object seen from each direction of ``directions_O`` (V, 3) in O,
    by the cameras in turn (camera ``i % len(cameras)`` takes view i), ``num_points`` kept by
    farthest-point sampling, with each view's `DepthView` (its ``p_FS`` the centroid of its own
    sampled cloud: for one view, the cloud itself). With ``X_OM``, the object is seen moved
    from where it is presented (O) to X_OM, the cloud still in O: what a fixed camera sees of
    an object that has moved since. A view that sees too little of the object is a ValueError."""
    shots = []
    X_OM = RigidTransform() if X_OM is None else X_OM
    for index, direction in enumerate(np.atleast_2d(directions_O)):
        camera = cameras[index % len(cameras)]
        X_WO = object_pose_for_view(camera.X_PB.GetDeterministicValue(), direction, distance)
        shot = _shoot(station, context, camera, X_WO, crop_radius, X_OM)
        if len(shot.points_O) < num_points // 4:
            raise ValueError(f"camera '{camera.name}': the view from {np.round(direction, 3)} sees "
                             f"{len(shot.points_O)} points of the object, too few for a cloud of {num_points}")
        shots.append(shot)
    start = time.perf_counter()
    points, normals = np.concatenate([s.points_O for s in shots]), np.concatenate([s.normals_O for s in shots])
    sampled_points, sampled_normals = sample_cloud(points, normals, num_points)
    centroids = [sampled_points.mean(axis=0)] if len(shots) == 1 else [s.sampled_centroid_O(num_points) for s in shots]
    views = tuple(shot.view(p_OS) for shot, p_OS in zip(shots, centroids))
    seconds = sum(s.seconds for s in shots) + time.perf_counter() - start
    return PartialCloud(sampled_points, sampled_normals, len(points), seconds, views)


def cloud_frame(points: np.ndarray, views: tuple[DepthView, ...] = (),
                offset: float = VIEW_CENTRE_OFFSET) -> RigidTransform:
    """The cloud frame K of a cloud given in some frame F with z up: the origin at the cloud's
    centroid or, given the depth views (in F) of the cameras that saw it, behind it by ``offset``
    times each view's shadow depth (`learned.points.free_space.seen_centre`: toward the object's
    centre, where the whole clouds the models learnt from are centred), the axes of F. Grasps
    planned from a cloud alone are in K (X_KH); on the object, X_FH = X_FK X_KH."""
    return RigidTransform(seen_centre(points, views, offset))
