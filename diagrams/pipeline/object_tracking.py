"""A palm mover that follows the object between closes: re-observed, registered, met where it lies.

A close nudges the object, so the next candidate is met off the pose it was planned at
(`diagrams.station.palm_mover`). `TrackedPalm` wraps a palm mover with a camera: before every
trial after the first it asks ``observe`` for a fresh cloud of the object in V (the frame the
pipeline's cloud was seen in; the hand out of the camera's way, as an arm would retract it),
registers that cloud to the reference (`learned.points.registration.register`, starting from
the last estimate: the pipeline's cloud, joined by every fresh cloud registered so far, so that a
partial first view grows toward the whole object) and brings the palm to X_VO X_OH: the planned grasp X_OH on the object
where it now lies (O: the frame the grasps were planned in, fixed to the object as the first
cloud showed it; for a cloud planned in its cloud frame K, K at first sight). A camera that
sees too little (``observe`` raises a ValueError, or returns a cloud `register` refuses) or a
registration that fits badly (overlap under ``min_overlap``) keeps the last estimate, recorded
as lost with its reason. It reads no object model: two clouds.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
from pydrake.math import RigidTransform

from hand_models import grasp_to_rigid_transform
from learned.points.registration import register

MIN_OVERLAP = 0.6  # of the fresh cloud within `learned.points.registration.INLIER_DISTANCE` of the reference
REFERENCE_POINTS = 2048  # the reference's points at most: a seeded choice of the clouds it joins


@dataclasses.dataclass(frozen=True)
class Track:
    """The object's pose in V that trial ``trial`` met it at, X_VO (4, 4); the registration's
    residual (m) and overlap (NaN for the first trial, which meets the object as seen); why
    the pose was kept from the last trial (None: registered) and the seconds observing and
    registering took."""

    trial: int
    X_VO: np.ndarray
    residual: float
    overlap: float
    lost: str | None
    seconds: float


class TrackedPalm:
    """The palm mover ``palm`` (one with ``place_palm(root_context, trial, X_VH, theta)``:
    `diagrams.station.palm_mover.SimulatedPalm`, `diagrams.station.palm_lcm.LcmPalm`) made to
    follow the object; ``observe(root_context)`` returns a fresh cloud of it in V (points and
    normals, each (N, 3)); ``points_O``, ``normals_O`` are the cloud the grasps were planned on.
    ``place(root_context, trial, q)`` as `diagrams.pipeline.palm_placement.RunVerifiedGrasp`
    calls it; ``tracks`` holds a `Track` per trial, ``points_O`` and ``normals_O`` the reference
    as it has grown. See the module doc."""

    def __init__(self, palm, observe: Callable, points_O: np.ndarray, normals_O: np.ndarray,
                 min_overlap: float = MIN_OVERLAP):
        self._palm, self._observe, self._min_overlap = palm, observe, min_overlap
        self.points_O, self.normals_O = np.asarray(points_O, float), np.asarray(normals_O, float)
        self.X_VO = RigidTransform()
        self.tracks: list[Track] = []

    def place(self, root_context, trial: int, q: np.ndarray):
        X_OH, theta = grasp_to_rigid_transform(np.asarray(q, dtype=float))
        if self.tracks:
            self.tracks.append(self._track(root_context, trial))
        else:
            self.tracks.append(Track(trial, self.X_VO.GetAsMatrix4(), float("nan"), float("nan"), None, 0.0))
        return self._palm.place_palm(root_context, trial, self.X_VO @ X_OH, theta)

    def _track(self, root_context, trial: int) -> Track:
        """Observes and registers; updates X_VO unless lost."""
        start = time.perf_counter()
        try:
            points_V, normals_V = self._observe(root_context)
            if np.shape(normals_V) != np.shape(points_V):
                raise ValueError(f"observe gave points of shape {np.shape(points_V)} and normals of shape "
                                 f"{np.shape(normals_V)}")
            fit = register(points_V, self.points_O, self.normals_O, [self.X_VO.inverse().GetAsMatrix4()])
        except ValueError as error:  # the camera saw too little, or gave no usable cloud
            return Track(trial, self.X_VO.GetAsMatrix4(), float("nan"), float("nan"), f"camera: {error}",
                         time.perf_counter() - start)
        lost = None
        if fit.overlap < self._min_overlap:
            lost = f"registration overlap {fit.overlap:.2f} < {self._min_overlap:g}"
        else:
            self.X_VO = RigidTransform(fit.X_RS).inverse()
            self._join(points_V, normals_V, fit.X_RS, trial)
        return Track(trial, self.X_VO.GetAsMatrix4(), fit.residual, fit.overlap, lost, time.perf_counter() - start)

    def _join(self, points_V: np.ndarray, normals_V: np.ndarray, X_OV: np.ndarray, trial: int) -> None:
        """The registered cloud, in O, joins the reference (`REFERENCE_POINTS` of them kept)."""
        points = np.concatenate([self.points_O, np.asarray(points_V, float) @ X_OV[:3, :3].T + X_OV[:3, 3]])
        normals = np.concatenate([self.normals_O, np.asarray(normals_V, float) @ X_OV[:3, :3].T])
        if len(points) > REFERENCE_POINTS:
            keep = np.random.default_rng(trial).choice(len(points), REFERENCE_POINTS, replace=False)
            points, normals = points[keep], normals[keep]
        self.points_O, self.normals_O = points, normals
