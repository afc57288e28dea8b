"""Outcome stability: whether a grasp's protocol outcome survives tiny changes of its start.

Grasps near a bifurcation of the contact dynamics (a finger that just catches or just misses
an edge) give different outcomes on different CPUs: floating-point differences of 1e-16 in
the first step grow through the contact events of the closing. A grasp is *stable* when
each of ``count`` perturbed starts gives the outcome reason of the unperturbed one. The
perturbations (`StabilityConfig`) move the palm by ``position`` along a random direction,
turn it by ``angle`` about a random axis and offset every joint by up to ``joint`` (kept in
its limits): 0.5 mm and 5 mrad by default. That is some 1e12 times floating-point noise, and
it has to be: a difference of 1e-16 grows through the contact events of the closing, and
perturbations of 50 um were seen to leave a grasp that flips between machines with one
outcome on every start. It is still below anything physical: a real hand repeats a pose to
about a millimetre, and the pre-check tolerates 5 mm of overlap. An outcome that survives
them is far from a bifurcation, so a test or a figure built on it does not depend on the
machine.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from diagrams.protocol.rollout import RolloutRunner
from hand_models import grasp_to_rigid_transform, rigid_transform_to_grasp


@dataclasses.dataclass(frozen=True)
class StabilityConfig:
    """The perturbations of a grasp's start: palm ``position`` (m) and ``angle`` (rad), each
    joint uniformly within +-``joint`` (rad), ``count`` of them drawn with ``seed``."""

    position: float = 5e-4
    angle: float = 5e-3
    joint: float = 5e-3
    count: int = 8
    seed: int = 0

    def __post_init__(self):
        for name in ("position", "angle", "joint"):
            if not getattr(self, name) > 0:
                raise ValueError(f"StabilityConfig.{name}: must be positive, got {getattr(self, name)}")
        if self.count < 1:
            raise ValueError(f"StabilityConfig.count: must be at least 1, got {self.count}")


@dataclasses.dataclass(frozen=True)
class OutcomeStability:
    """The outcome reason and displacement (m) of the grasp and of each perturbed start;
    ``stable``: every perturbed start gave the grasp's own reason."""

    reason: str
    displacement: float
    perturbed_reasons: tuple[str, ...]
    perturbed_displacements: tuple[float, ...]

    @property
    def stable(self) -> bool:
        return all(reason == self.reason for reason in self.perturbed_reasons)


def perturbed_grasps(q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                     config: StabilityConfig = StabilityConfig()) -> np.ndarray:
    """``config.count`` perturbed copies (count, 29) of grasp q, joints clipped to [lower, upper]."""
    rng = np.random.default_rng(config.seed)
    X_OH, theta = grasp_to_rigid_transform(np.asarray(q, dtype=float))
    grasps = []
    for _ in range(config.count):
        direction, axis = rng.normal(size=3), rng.normal(size=3)
        turn = RotationMatrix(AngleAxis(config.angle, axis / np.linalg.norm(axis)))
        X_OH_moved = RigidTransform(X_OH.rotation() @ turn,
                                    X_OH.translation() + config.position * direction / np.linalg.norm(direction))
        theta_moved = np.clip(theta + rng.uniform(-config.joint, config.joint, theta.shape), lower, upper)
        grasps.append(rigid_transform_to_grasp(X_OH_moved, theta_moved))
    return np.array(grasps)


def outcome_stability(runner: RolloutRunner, q: np.ndarray,
                      config: StabilityConfig = StabilityConfig()) -> OutcomeStability:
    """Runs grasp q and its perturbed starts (`perturbed_grasps`) under the protocol."""
    main = runner.run(q).outcome
    perturbed = [runner.run(p).outcome for p in perturbed_grasps(q, runner.hand.lower, runner.hand.upper, config)]
    return OutcomeStability(main.reason, main.displacement, tuple(o.reason for o in perturbed),
                            tuple(o.displacement for o in perturbed))
