"""The shipped weights (``learned/weights/``) as loaded models, for checks of what they saw."""

from __future__ import annotations

from learned.completion.model import ViewCompletion
from learned.diffusion.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.provenance import Provenance, check_held_out
from learned.refiner.model import REFINER_WEIGHTS, TactileRefiner
from learned.tactile.encoder import GraphTactileEncoder, MlpTactileEncoder
from learned.where2grasp.model import Where2Grasp
from object_models.holdout import seen_holdout


def shipped_provenances() -> list[Provenance | None]:
    """The provenance of every shipped model: palm-diffusion, diffusion-unanchored, Where2Grasp,
    the tactile encoders, the view completion and the refiners."""
    models = [GraspDiffusion.from_pretrained(ANCHORED_WEIGHTS), GraspDiffusion.from_pretrained(UNANCHORED_WEIGHTS),
              Where2Grasp.from_pretrained(), GraphTactileEncoder.from_pretrained(), MlpTactileEncoder.from_pretrained(),
              ViewCompletion.from_pretrained(),
              *(TactileRefiner.from_pretrained(d) for d in REFINER_WEIGHTS)]
    return [m.provenance for m in models]


def shipped_holdout(name: str, count: int) -> tuple[str, ...]:
    """The first ``count`` ids of the seen holdout set ``name``, refused (ValueError) if a
    shipped model trained on one of them or, for the report holdout, was selected on one:
    choosing among models looks at the selection holdout, training never does."""
    ids = seen_holdout(name)
    if count > len(ids):
        raise ValueError(f"--objects {count}: the {name} holdout has {len(ids)} objects")
    provenances = shipped_provenances()
    if name == "selection":
        provenances = [p and Provenance(p.trained_on, ()) for p in provenances]
    check_held_out(ids[:count], provenances, f"the {name} holdout")
    return ids[:count]
