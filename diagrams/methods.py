"""The interface every grasp method implements, and the registry that ``palmgrasp eval`` uses.

A method receives the object's point cloud (and its library entry) and returns its grasps
ranked best first; the runner executes the first G. Under the fair-comparison rule every
method gets the same ``num_candidates`` budget and ranks with its own score.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Callable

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


def penetration_depths(request: GraspRequest, q: np.ndarray) -> np.ndarray:
    """The protocol's pre-check penetration (m) at each grasp q (B, 29) on the request's object,
    from a station without tactile sensors (phase 1, which a method may run)."""
    from diagrams.rollout import RolloutRunner
    probe = RolloutRunner(request.hand, request.asset, verification=True, tactile=False)  # geometry only
    return np.array([probe.precheck(candidate)[1] for candidate in q])


_REGISTRY: dict[str, Callable[[], GraspMethod]] = {}


def register_method(name: str):
    """Class decorator that makes a method available to ``make_method`` and ``palmgrasp eval``."""
    def decorate(factory):
        if name in _REGISTRY:
            raise ValueError(f"grasp method '{name}' is registered twice")
        _REGISTRY[name] = factory
        factory.name = name
        return factory
    return decorate


def method_names() -> list[str]:
    _load_builtin_methods()
    return sorted(_REGISTRY)


def make_method(name: str) -> GraspMethod:
    """The registered method ``name``; an unknown name is a ValueError listing the known ones."""
    _load_builtin_methods()
    if name not in _REGISTRY:
        raise ValueError(f"grasp method '{name}': unknown (known: {', '.join(sorted(_REGISTRY))})")
    return _REGISTRY[name]()


def _load_builtin_methods() -> None:
    import diagrams.heuristic  # noqa: F401  (registers 'heuristic')
    import diagrams.force_closure_method  # noqa: F401  (registers 'force-closure')
    import diagrams.diffusion_methods  # noqa: F401  (registers 'palm-diffusion', 'diffusion-unanchored')
