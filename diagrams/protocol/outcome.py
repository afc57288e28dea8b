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


@dataclasses.dataclass(frozen=True)
class GraspOutcome:
    """Judgement of one hold: success iff the object moved at most the protocol's threshold.

    ``displacement`` is the object's centre-of-mass displacement over the hold (m);
    ``detail`` carries a human-readable explanation (e.g. the exception of a sim_error).
    """

    success: bool
    reason: str
    displacement: float = float("nan")
    detail: str = ""

    def __post_init__(self):
        if self.reason not in REASONS + (PENDING,):
            raise ValueError(f"grasp outcome: unknown reason '{self.reason}' (known: {REASONS})")
        if self.success != (self.reason == SUCCESS):
            raise ValueError(f"grasp outcome: success={self.success} contradicts reason '{self.reason}'")
