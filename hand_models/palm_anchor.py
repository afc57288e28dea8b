"""The palm anchor point A: where a palm grasp presses the object.

p_HA = (a, 0, h) in the palm frame H: on the palmar face of the palm box (h = half its
thickness), ``PALM_ANCHOR_TOWARD_FINGERS`` = a towards the finger bases. The heuristic puts A
over a surface point, and the grasp diffusion model's training anchors are the cloud points
nearest to A.
"""

from __future__ import annotations

import numpy as np

from hand_models.spec import HandSpec

PALM_ANCHOR_TOWARD_FINGERS = 0.03  # m, from the palm centre along +x_H


def palm_anchor_H(spec: HandSpec) -> np.ndarray:
    """p_HA (3,) for the hand's palm box; a ValueError if the palm is not one box."""
    primitives = spec.collision_primitives()[spec.palm_link]
    if len(primitives) != 1 or primitives[0][0] != "box":
        raise ValueError(f"hand '{spec.name}': the palm anchor needs a palm of one box, got "
                         f"{[kind for kind, _, _ in primitives]}")
    (_, X_LG, size), = primitives
    return X_LG[:3, 3] + np.array([PALM_ANCHOR_TOWARD_FINGERS, 0.0, size[2] / 2])
