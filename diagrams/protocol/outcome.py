"""The outcome of one grasp under the protocol, and the closed list of failure reasons."""

from __future__ import annotations

import dataclasses

SUCCESS = "success"
PENETRATION = "penetration"
INVALID = "invalid"
DROPPED = "dropped"
SLIPPED = "slipped"
SIM_ERROR = "sim_error"
METHOD_ERROR = "method_error"  # the method raised on the object, or returned another number than G
REASONS = (SUCCESS, PENETRATION, INVALID, DROPPED, SLIPPED, SIM_ERROR, METHOD_ERROR)
PENDING = "pending"  # not a verdict: the hold has not been judged yet
# The hold's load directions in O: -z is the hold (gravity); all six are the disturbance test.
DISTURBANCE_DIRECTIONS_O = {
    "-z": (0.0, 0.0, -1.0), "+z": (0.0, 0.0, 1.0), "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
}


@dataclasses.dataclass(frozen=True)
class GraspOutcome:
    """Judgement of one hold: success iff the object moved at most the protocol's threshold.

    ``displacement`` is the object's centre-of-mass displacement over the hold (m), the
    protocol's measure; ``detail`` carries a human-readable explanation (e.g. the exception of
    a sim_error, or for a drop `drop_detail`). What a drop adds (None for any other outcome):
    ``lost_at``, the time into the hold (s) of the last sampled state in which the hand
    touches the object (0.0: no contact in the hold at all), and ``displacement_at_loss``, the
    object's displacement from the hold's start then (m). They are information only: the
    verdict never reads them.
    """

    success: bool
    reason: str
    displacement: float = float("nan")
    detail: str = ""
    lost_at: float | None = None
    displacement_at_loss: float | None = None

    def __post_init__(self):
        if self.reason not in REASONS + (PENDING,):
            raise ValueError(f"grasp outcome: unknown reason '{self.reason}' (known: {REASONS})")
        if self.success != (self.reason == SUCCESS):
            raise ValueError(f"grasp outcome: success={self.success} contradicts reason '{self.reason}'")


def length_text(metres: float) -> str:
    """A length for a person: millimetres below a metre (``20.4 mm``), metres above (``18.4 m``)."""
    return f"{1e3 * metres:.1f} mm" if abs(metres) < 1.0 else f"{metres:.1f} m"


def drop_detail(lost_at: float, displacement_at_loss: float, displacement: float, hold_duration: float) -> str:
    """What a drop reports in its ``detail``: when contact was lost and how far the object had
    moved then, beside the protocol's displacement over the whole hold."""
    after = f"{length_text(displacement)} after the {hold_duration:g} s hold"
    if lost_at <= 0.0:
        return f"no hand contact from the start of the hold ({after})"
    return (f"contact lost {lost_at:.3f} s into the hold (displacement {length_text(displacement_at_loss)} "
            f"then; {after})")


def dropped(displacement: float, lost_at: float, displacement_at_loss: float, hold_duration: float) -> GraspOutcome:
    """A `dropped` outcome with what a drop reports (`drop_detail`)."""
    return GraspOutcome(False, DROPPED, displacement, drop_detail(lost_at, displacement_at_loss, displacement,
                                                                  hold_duration),
                        round(float(lost_at), 9), float(displacement_at_loss))  # lost_at: a whole step
