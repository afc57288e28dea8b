"""The shipped weights (``learned/weights/``) as loaded models, for checks of what they saw."""

from __future__ import annotations

from learned.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.provenance import Provenance
from learned.where2grasp import Where2Grasp


def shipped_provenances() -> list[Provenance | None]:
    """The provenance of every shipped model: palm-diffusion, diffusion-unanchored, Where2Grasp."""
    models = [GraspDiffusion.from_pretrained(ANCHORED_WEIGHTS), GraspDiffusion.from_pretrained(UNANCHORED_WEIGHTS),
              Where2Grasp.from_pretrained()]
    return [m.provenance for m in models]
