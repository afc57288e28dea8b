"""The interface every grasp method implements (the registry is `diagrams.methods.registry`).

A method receives what protocol v1's fair-comparison rule allows and nothing more
(``docs/protocol.md``): the object's point cloud (points and outward normals in O), the
candidate budget, G, a seeded generator, the hand, and a verifier that runs phases 1-3 only
(`diagrams.protocol.verifier.GraspVerifier`: the pre-check and settle-close in verification
mode, no hold, no outcome; it counts what it ran). A method that optimises against the
object's shape declares ``needs_geometry = True`` and then also gets `ObjectGeometry`, the
signed-distance grid alone: no mass, category, split, id or hold. The runner executes
exactly G grasps and refuses another number; a method that raises fails all G.

From a cloud alone (a camera's view, a file: `diagrams.runs.cloud_grasps`) there is no object
model, so no verifier and no geometry: only methods that declare ``from_cloud = True`` run there.
Where the cameras that gave the cloud are known, the request carries their depth views
(`learned.points.free_space.DepthView`), so a method can keep the hand out of the space they
never saw.

Python cannot stop a method that digs into another object's private attributes; what the
interface hands over is the rule, and the runner records how much verification each method ran.
"""

from __future__ import annotations

import abc
import dataclasses
from pathlib import Path

import numpy as np

from diagrams.protocol.verifier import GraspVerifier
from hand_models import GRASP_DIM, HandSpec
from learned.points.cloud_checks import check_cloud
from learned.points.free_space import DepthView
from object_models.sdf import SdfGrid


@dataclasses.dataclass(frozen=True)
class ObjectGeometry:
    """The object's shape for methods that declare ``needs_geometry``: its SDF grid in O."""

    sdf: SdfGrid


@dataclasses.dataclass
class GraspRequest:
    """What a method is given for one object: points and outward normals in O, shape (N, 3);
    the candidate budget and G; ``rng``, seeded by the run; the phase 1-3 ``verifier`` (None
    when only a cloud is known); ``geometry`` only when the method declares ``needs_geometry``;
    ``views``, the depth views in O of the cameras that gave the cloud, where known."""

    points_O: np.ndarray
    normals_O: np.ndarray
    hand: HandSpec
    num_candidates: int
    num_grasps: int
    rng: np.random.Generator
    verifier: GraspVerifier | None
    geometry: ObjectGeometry | None = None
    views: tuple[DepthView, ...] = ()

    def __post_init__(self):
        check_cloud(self.points_O, self.normals_O, "grasp request")
        if not 0 < self.num_grasps <= self.num_candidates:
            raise ValueError(f"grasp request: need 0 < num_grasps <= num_candidates, got {self.num_grasps} "
                             f"and {self.num_candidates}")
        self.views = tuple(self.views)
        if not all(isinstance(view, DepthView) for view in self.views):
            raise ValueError(f"grasp request: views must be DepthViews, got "
                             f"{sorted({type(view).__name__ for view in self.views})}")


@dataclasses.dataclass
class RankedGrasps:
    """Grasps q (G, 29) best first, with the method's own scores (G,), higher is better, and
    optionally ``details``: named per-grasp numbers (each (G,)) a run records with each grasp,
    such as a refiner's critic mean and whether it moved the grasp."""

    q: np.ndarray
    scores: np.ndarray
    details: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.q.ndim != 2 or self.q.shape[1] != GRASP_DIM:
            raise ValueError(f"ranked grasps: q must have shape (G, {GRASP_DIM}), got {self.q.shape}")
        if self.scores.shape != (len(self.q),):
            raise ValueError(f"ranked grasps: {len(self.q)} grasps but scores of shape {self.scores.shape}")
        for name, values in self.details.items():
            if np.shape(values) != (len(self.q),):
                raise ValueError(f"ranked grasps: {len(self.q)} grasps but detail '{name}' of shape "
                                 f"{np.shape(values)}")

    def detail(self, index: int) -> dict[str, float]:
        """Grasp ``index``'s details as plain numbers (None where not finite)."""
        return {name: (float(values[index]) if np.isfinite(values[index]) else None)
                for name, values in self.details.items()}


class GraspMethod(abc.ABC):
    """A grasp method: ``propose`` returns ``request.num_grasps`` grasps ranked best first.
    ``needs_geometry``: the method optimises against the object's SDF (`ObjectGeometry`);
    ``from_cloud``: it also proposes from a cloud alone (a request without a verifier);
    ``from_cloud_with_hand``: it proposes from a cloud alone but closes the hand at some of its
    candidates (a request whose verifier stands for the hand; it reads no object model)."""

    name: str
    needs_geometry: bool = False
    from_cloud: bool = False
    from_cloud_with_hand: bool = False

    @abc.abstractmethod
    def propose(self, request: GraspRequest) -> RankedGrasps:
        ...

    def load_weights(self) -> tuple[Path, ...]:
        """Loads every saved model ``propose`` reads (once per process, as ``propose`` would)
        and returns their directories, so a run loads and digests them before it starts and a
        missing or damaged file fails the run, not every object; () for a method without
        saved models."""
        return ()
