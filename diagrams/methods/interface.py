"""The interface every grasp method implements (the registry is `diagrams.methods.registry`).

A method receives the object's point cloud (and its library entry) and returns its grasps
ranked best first; the runner executes the first G. Under the fair-comparison rule every
method gets the same ``num_candidates`` budget and ranks with its own score.
"""

from __future__ import annotations

import abc
import dataclasses

import numpy as np

from hand_models import GRASP_DIM, HandSpec
from object_models import ObjectAsset


@dataclasses.dataclass
class GraspRequest:
    """What a method is given for one object: points and outward normals in O, shape (N, 3)."""

    points_O: np.ndarray
    normals_O: np.ndarray
    asset: ObjectAsset
    hand: HandSpec
    num_candidates: int
    num_grasps: int
    rng: np.random.Generator

    def __post_init__(self):
        for name in ("points_O", "normals_O"):
            cloud = np.asarray(getattr(self, name))
            if cloud.ndim != 2 or cloud.shape[1] != 3 or len(cloud) == 0:
                raise ValueError(f"grasp request for '{self.asset.id}': {name} must have shape (N, 3) "
                                 f"with N > 0, got {cloud.shape}")
            if not np.all(np.isfinite(cloud)):
                raise ValueError(f"grasp request for '{self.asset.id}': {name} holds "
                                 f"{int(np.sum(~np.isfinite(cloud)))} NaN or infinite values")
        if len(self.points_O) != len(self.normals_O):
            raise ValueError(f"grasp request for '{self.asset.id}': {len(self.points_O)} points but "
                             f"{len(self.normals_O)} normals")
        if not 0 < self.num_grasps <= self.num_candidates:
            raise ValueError(f"grasp request for '{self.asset.id}': need 0 < num_grasps <= num_candidates, "
                             f"got {self.num_grasps} and {self.num_candidates}")


@dataclasses.dataclass
class RankedGrasps:
    """Grasps q (G, 29) best first, with the method's own scores (G,), higher is better."""

    q: np.ndarray
    scores: np.ndarray

    def __post_init__(self):
        if self.q.ndim != 2 or self.q.shape[1] != GRASP_DIM:
            raise ValueError(f"ranked grasps: q must have shape (G, {GRASP_DIM}), got {self.q.shape}")
        if self.scores.shape != (len(self.q),):
            raise ValueError(f"ranked grasps: {len(self.q)} grasps but scores of shape {self.scores.shape}")


class GraspMethod(abc.ABC):
    """A grasp method: ``propose`` returns ``request.num_grasps`` grasps ranked best first."""

    name: str

    @abc.abstractmethod
    def propose(self, request: GraspRequest) -> RankedGrasps:
        ...
