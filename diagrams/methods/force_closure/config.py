"""Every hyperparameter of the force-closure optimiser, in one dataclass."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class ForceClosureConfig:
    """Hyperparameters of `diagrams.methods.force_closure.optimize_grasps`; lengths in m, angles in rad.

    Read and written with `learned.config_io` (unknown keys are a ValueError).
    """

    # Contacts and geometry samples.
    num_contacts: int = 12  # K contact points per hand, drawn from the candidates
    palm_contact_grid: tuple[int, int] = (3, 3)  # candidate grid (rows, columns) on the palm
    phalanx_contact_grid: tuple[int, int] = (3, 2)  # candidate grid on each phalanx
    object_points: int = 256  # object surface points sampled (once per run) for E_pen
    spheres_per_capsule: int = 3  # spheres along each capsule for E_spen and E_pen

    # Initialisation: the palm faces a sampled surface point p along its normal n.
    init_distance: tuple[float, float] = (0.01, 0.03)  # palmar face to p along n, uniform range
    init_toward_fingers: float = 0.03  # p sits this far from the palm centre toward the fingers
    init_tilt: float = 0.2  # std of a random rotation of the palm about an axis across n
    init_flexion: tuple[float, float] = (0.1, 0.4)  # flexion joints uniform in this range
    init_joint_jitter: float = 0.1  # std of noise added to the open pose on the other joints

    # Energy weights: E = w_fc E_fc + w_dis E_dis + w_pen E_pen + w_spen E_spen + w_joint E_joint.
    w_fc: float = 1.0
    w_dis: float = 100.0
    w_pen: float = 300.0  # 3x DexGraspNet's: 256 object points see less of a finger than its ~2000
    w_spen: float = 10.0
    w_joint: float = 1.0

    # Annealing (DexGraspNet's MALA-like schedule, shortened).
    iterations: int = 250  # 0 returns the initial grasps
    # RMS-normalised step per coordinate of q at the start, per group of coordinates. The joints
    # need ~1 rad of travel in `iterations` steps, so their step is 8x DexGraspNet's 0.005.
    step_translation: float = 0.005  # palm position q[:3], m
    step_rotation: float = 0.005  # 6-D rotation q[3:9] (unitless; ~rad for small turns)
    step_joint: float = 0.04  # joints q[9:], rad
    step_decay: float = 0.98  # the step shrinks by this factor every step_period iterations
    step_period: int = 10
    rms_mu: float = 0.98  # weight of the newest squared gradient in the RMS average
    rms_shared: bool = True  # one RMS per coordinate, averaged over the candidates (DexGraspNet); else each its own
    switch_probability: float = 0.2  # chance per contact and step of jumping to a random candidate
    temperature: float = 18.0  # Metropolis temperature at the start
    # The temperature shrinks by this factor every annealing_period: 0.9 ends 250 iterations near
    # 0.1, well below a contact's w_dis * |phi| (~1 per cm), so late switches to far candidates are
    # rejected; DexGraspNet's 0.95 would end near 1.4 and keep accepting them.
    temperature_decay: float = 0.90
    annealing_period: int = 5

    def __post_init__(self):
        for name in ("num_contacts", "object_points", "spheres_per_capsule", "step_period", "annealing_period"):
            if getattr(self, name) < 1:
                raise ValueError(f"force-closure config: {name} must be at least 1, got {getattr(self, name)}")
        if self.iterations < 0:
            raise ValueError(f"force-closure config: iterations must not be negative, got {self.iterations}")
        for name in ("init_distance", "init_flexion"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"force-closure config: {name} must be (low, high) with low <= high, "
                                 f"got {getattr(self, name)}")
        if not 0.0 <= self.switch_probability <= 1.0:
            raise ValueError(f"force-closure config: switch_probability must lie in [0, 1], "
                             f"got {self.switch_probability}")
        for name in ("step_translation", "step_rotation", "step_joint"):
            if getattr(self, name) < 0:
                raise ValueError(f"force-closure config: {name} must not be negative, got {getattr(self, name)}")
        if not self.temperature > 0:
            raise ValueError(f"force-closure config: temperature must be positive, got {self.temperature}")
