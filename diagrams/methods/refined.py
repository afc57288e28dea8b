"""Tactile refinement on top of any generator (paper II-D): the full method and its ablations.

For one object, `TactileRefinedMethod` asks its base method (``palm-diffusion``,
``diffusion-unanchored``, ``force-closure``) for the whole candidate budget, ranked; then
1. verifies every candidate that passes the pre-check (protocol phases 1-3 through the
   request's verifier: settle and close, no hold) and reads its settled signature, the joint
   angles and taxel pressures a real hand reports (a refiner without tactile input reads no
   signature, so it only pre-checks them: nothing is settle-closed for it);
2. embeds each signature with the frozen tactile encoder the refiner was trained on (z_t), and
   the cloud with the frozen object feature (`GraspDiffusion.object_feature` of the shipped
   unanchored model);
3. refines each verified candidate (`learned.refiner.model.refine`: joints, then pose; a step is
   kept only if it strictly raises the ensemble mean critic; the unrefined candidate is the
   no-op) and pre-checks the refined grasps (phase 1): one that fails falls back to its
   unrefined candidate. A refined q' is not verified again (that would double the settle-close
   cost); its critic value is scored with the signature read at q;
4. ranks the verified candidates by the ensemble's lower confidence bound, mean - std over
   the members (`RANKING`: a refined grasp far from the training rows, where the members
   disagree, ranks below an equally scored one they agree on), then the candidates that
   failed the pre-check, in the base method's order, and returns G, with the details
   ``critic_mean`` and ``critic_std`` (the ensemble's success probability at the returned
   grasp) and ``refined`` (1 where a refined grasp replaced the candidate, 0 for the no-op),
   NaN for the candidates that failed the pre-check.

Everything it simulates goes through the verifier and is counted (``settle_close``: one per
verified candidate; ``precheck``: the base's and the refined grasps').
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from diagrams.methods.diffusion import shipped_model
from diagrams.methods.interface import GraspMethod, GraspRequest, RankedGrasps
from diagrams.methods.registry import make_method
from diagrams.protocol.verifier import GraspVerifier, VerifiedGrasp
from hand_models import HandSpec
from learned.refiner.model import REFINER_WEIGHTS, Refined, TactileRefiner, refine
from learned.tactile.encoder import ENCODERS, TactileEncoder

RANKING = "lcb"  # or "mean": the ensemble mean alone
JOINT_STEPS, POSE_STEPS = 3, 3
DETAILS = ("critic_mean", "critic_std", "refined")  # per returned grasp (`RankedGrasps.details`)


@functools.lru_cache(maxsize=4)
def load_refiner(directory: Path) -> tuple[TactileRefiner, TactileEncoder | None]:
    """The refiner saved in ``directory`` and the shipped encoder it reads (checked against
    each other), loaded once per process."""
    refiner = TactileRefiner.from_pretrained(directory)
    encoder = None
    if refiner.config.tactile:
        encoder_class = next(cls for cls in ENCODERS.values() if cls.model_name == refiner.config.encoder_model)
        encoder = encoder_class.from_pretrained()
    refiner.check_encoder(encoder)
    return refiner, encoder


@dataclasses.dataclass
class RefinementStats:
    """What the last `propose` did: candidates verified, refined candidates kept (not the
    no-op), refined grasps that failed the pre-check and fell back; and the wall seconds of
    its stages: the base method's proposal, the verification of its candidates, and the rest
    (embedding, refinement, the refined grasps' pre-check, ranking)."""

    verified: int = 0
    moved: int = 0
    fell_back: int = 0
    base_s: float = 0.0
    verify_s: float = 0.0
    refine_s: float = 0.0


class TactileRefinedMethod(GraspMethod):
    """``base`` (a registered method name) refined by the refiner at ``weights`` (see the module doc)."""

    base: str
    weights: Path

    def __init__(self):
        self.stats = RefinementStats()

    @property
    def needs_geometry(self) -> bool:
        return make_method(self.base).needs_geometry

    def load_weights(self) -> tuple[Path, ...]:
        """The refiner, its tactile encoder, the object feature's model and the base method's."""
        _, encoder = load_refiner(self.weights)
        found = [self.weights, *([] if encoder is None else [encoder.weights_dir]),
                 shipped_model(anchored=False).weights_dir, *make_method(self.base).load_weights()]
        return tuple(dict.fromkeys(Path(d) for d in found))

    def propose(self, request: GraspRequest) -> RankedGrasps:
        if request.verifier is None:
            raise ValueError(f"{self.base} + tactile refiner: needs a verifier (settle-close to read tactile); "
                             f"a cloud alone cannot be refined")
        refiner, encoder = load_refiner(self.weights)
        start = time.perf_counter()
        candidates = make_method(self.base).propose(dataclasses.replace(request, num_grasps=request.num_candidates))
        base_s = time.perf_counter() - start
        ranked, self.stats = refine_candidates(refiner, encoder, request.verifier, candidates.q, request.points_O,
                                               request.hand, request.num_grasps)
        self.stats.base_s = base_s
        return ranked


def refine_candidates(refiner: TactileRefiner, encoder: TactileEncoder | None, verifier: GraspVerifier,
                      candidates: np.ndarray, points_O: np.ndarray, hand: HandSpec,
                      num_grasps: int) -> tuple[RankedGrasps, RefinementStats]:
    """Steps 1-4 of the module doc on candidates (n, 29) in the base method's order: the best
    ``num_grasps`` and what was done (``verified``: the candidates that passed the pre-check
    and, with an encoder, settle-close)."""
    start = time.perf_counter()
    if encoder is None:  # the critic reads q and the cloud only: the pre-check is all it needs
        verified = [None] * len(candidates)
        good = verifier.passes(verifier.penetration(candidates))
    else:
        verified = [settle_close(verifier, q) for q in candidates]
        good = np.array([v is not None and v.precheck_failure is None for v in verified])
    verify_s = time.perf_counter() - start
    ranked, stats = refine_verified(refiner, encoder, candidates, verified, good, points_O, hand, num_grasps,
                                    lambda q: verifier.passes(verifier.penetration(q)))
    stats.verify_s = verify_s
    return ranked, stats


def refine_passing(refiner: TactileRefiner, start: np.ndarray, z_t, cloud, hand: HandSpec,
                   passes: Callable[[np.ndarray], np.ndarray], joint_steps: int = JOINT_STEPS,
                   pose_steps: int = POSE_STEPS, step_scale: float = 1.0,
                   min_gain: float = 0.0) -> tuple[np.ndarray, np.ndarray, Refined]:
    """The actor's steps on verified candidates ``start`` (n, 29) (`refine`'s settings), each
    refined grasp that fails ``passes(q)`` (the pre-check) falling back to its candidate:
    (the grasps (n, 29), whether each moved (n, bool), `refine`'s result before the fallback)."""
    refined = refine(refiner, torch.as_tensor(start, dtype=torch.float32), z_t, cloud, hand.lower, hand.upper,
                     joint_steps, pose_steps, step_scale, min_gain)
    final, moved = refined.q.double().numpy(), ~refined.refused.numpy()
    if moved.any():
        back = np.flatnonzero(moved)[~passes(final[moved])]
        final[back], moved[back] = start[back], False
    return final, moved, refined


def refine_verified(refiner: TactileRefiner, encoder: TactileEncoder | None, candidates: np.ndarray,
                    verified: list[VerifiedGrasp | None], good: np.ndarray, points_O: np.ndarray, hand: HandSpec,
                    num_grasps: int, passes: Callable[[np.ndarray], np.ndarray], actor: bool = True,
                    rest: np.ndarray | None = None, min_gain: float = 0.0) -> tuple[RankedGrasps, RefinementStats]:
    """Steps 2-4 of the module doc: the best ``num_grasps`` of candidates (n, 29) whose
    signatures ``verified`` (n; None where not read) were read where ``good`` (n, bool), then
    ``rest`` (m, 29; default: the candidates not ``good``, in their order) unscored.
    ``passes(q)`` is the pre-check a refined grasp must pass (else it falls back to its
    candidate); ``actor=False`` keeps every candidate as it is (the critic re-ranks them);
    ``min_gain`` is `refine`'s acceptance margin."""
    start_s = time.perf_counter()
    stats = RefinementStats(verified=int(good.sum()))
    rest = candidates[~good] if rest is None else rest
    if not good.any():
        kept = min(num_grasps, len(rest))
        nothing = {name: np.full(kept, np.nan) for name in DETAILS}
        return RankedGrasps(rest[:num_grasps], np.full(kept, -np.inf), nothing), stats
    cloud = shipped_model(anchored=False).object_feature(points_O)
    z_t = None
    if encoder is not None:
        with torch.no_grad():
            z_t = encoder(np.stack([verified[i].pressure for i in np.flatnonzero(good)]),
                          np.stack([verified[i].theta for i in np.flatnonzero(good)]))
    steps = (JOINT_STEPS, POSE_STEPS) if actor else (0, 0)
    final, moved, refined = refine_passing(refiner, candidates[good], z_t, cloud, hand, passes, *steps,
                                           min_gain=min_gain)
    stats.fell_back = int((~refined.refused.numpy()).sum() - moved.sum())
    stats.moved = int(moved.sum())
    score, mean, std = critic_score(refiner, final, z_t, cloud)
    order = np.argsort(-score, kind="stable")
    q_all = np.concatenate([final[order], rest])
    scores = np.concatenate([score[order], np.full(len(rest), -np.inf)])
    stats.refine_s = time.perf_counter() - start_s
    unverified = np.full(len(rest), np.nan)
    details = {name: np.concatenate([column[order], unverified])[:num_grasps]
               for name, column in zip(DETAILS, (mean, std, moved.astype(float)))}
    return RankedGrasps(q_all[:num_grasps], scores[:num_grasps], details), stats


def critic_score(refiner: TactileRefiner, q: np.ndarray, z_t, cloud) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ranking score (`RANKING`) of grasps q (n, 29), and the ensemble's mean and std of
    the success probability, each (n,)."""
    with torch.no_grad():
        values = torch.sigmoid(refiner.critic_logits(torch.as_tensor(q, dtype=torch.float32), z_t, cloud))
    mean, std = values.mean(0).double().numpy(), values.std(0).double().numpy()
    return (mean - std if RANKING == "lcb" else mean), mean, std


def settle_close(verifier: GraspVerifier, q, precheck: bool = True):
    """The verified grasp (`GraspVerifier.settle_close`'s ``precheck``), or None where the
    simulation failed or diverged (joint angles or pressures not finite); it then ranks with the
    candidates that failed the pre-check."""
    try:
        verified = verifier.settle_close(q, precheck)
    except (RuntimeError, ValueError):
        return None
    read = [values for values in (verified.theta, verified.pressure) if values is not None]
    return verified if all(np.all(np.isfinite(values)) for values in read) else None


class TactileRefined(TactileRefinedMethod):
    """The full pipeline: palm-diffusion, the graph encoder, the refiner."""

    description = "the full pipeline: palm-diffusion candidates settle-closed, refined on their tactile signatures"
    base, weights = "palm-diffusion", REFINER_WEIGHTS[0]


class RefinedWithoutTactile(TactileRefinedMethod):
    """Ablation: the critic on q and the cloud only."""

    description = "ablation: the refiner's critic on q and the cloud only, no tactile input"
    base, weights = "palm-diffusion", REFINER_WEIGHTS[1]


class RefinedWithMlpEncoder(TactileRefinedMethod):
    """Ablation: the MLP tactile encoder in place of the graph encoder."""

    description = "ablation: the MLP tactile encoder in place of the graph encoder"
    base, weights = "palm-diffusion", REFINER_WEIGHTS[2]


class RefinedUnanchored(TactileRefinedMethod):
    """Ablation: without Where2Grasp (unanchored diffusion candidates), the same refiner."""

    description = "ablation: the tactile refiner on unanchored diffusion candidates (no Where2Grasp)"
    base, weights = "diffusion-unanchored", REFINER_WEIGHTS[0]


class RefinedForceClosure(TactileRefinedMethod):
    """The refiner on force-closure candidates."""

    description = "the tactile refiner on force-closure candidates"
    base, weights = "force-closure", REFINER_WEIGHTS[0]
