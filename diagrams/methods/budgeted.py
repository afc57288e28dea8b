"""The deployable full pipeline: plan from the cloud, verify at most k candidates by closing the
hand, refine, execute (issue 28). No object model enters it.

For one object, `BudgetedTactileRefined`
1. asks palm-diffusion for the whole candidate budget from the cloud alone (its ranking then
   reads the cloud's pre-check stand-in, `CloudPreCheck`, never the object model);
2. scores every candidate that passes that stand-in with the stability proxy, the shipped
   critic without tactile input (``refined-no-tactile``'s ensemble: q and the cloud, no
   closing), and verifies the best k (`split_for_verification`): the hand settles and closes
   at each through the request's verifier (``precheck=False``: wherever it is told, as a real
   hand closes, never refused by the model's penetration test), which returns the joint
   angles and taxel pressures (in a diagram, `diagrams.pipeline.verification.GraspVerification`
   reads them from the hand's ports instead);
3. refines the verified candidates on their signatures (`refine_verified`: the
   ``tactile-refined`` refiner, ``actor`` on or off, a step kept only where the critic rises by
   more than `accept_margin`: 0.02 from a cloud without views, any gain with them) and ranks
   them with the unverified ones (`RANKING`, chosen on the selection holdout: "merged", every
   candidate by its critic's lower confidence bound, the tactile critic's where the hand closed
   and the proxy's elsewhere, so a candidate the hand found wanting gives way; "verified-first"
   puts the verified ones first), then those that failed.

So with k = 64 it verifies what ``tactile-refined`` verifies, from the cloud's pre-check; with
k < G, the executed grasps beyond the k verified ones are the proxy's best.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from diagrams.methods.diffusion import shipped_model
from diagrams.methods.grasp_projection import COMPLETION_ALLOWANCE, CloudPreCheck
from diagrams.methods.interface import GraspRequest, RankedGrasps
from diagrams.methods.refined import (
    RefinementStats,
    TactileRefinedMethod,
    critic_score,
    load_refiner,
    refine_verified,
    settle_close,
)
from diagrams.methods.registry import make_method
from diagrams.protocol.precheck import passes_penetration
from diagrams.station.config import ProtocolConfig
from hand_models import HandSpec
from learned.points.free_space import DepthView
from learned.refiner.model import REFINER_WEIGHTS

PROXY_WEIGHTS = REFINER_WEIGHTS[1]  # the critic without tactile input
RANKINGS = ("verified-first", "merged")
RANKING = "merged"  # chosen on the selection holdout (benchmarks/verify_budget_sr.py --split selection)
ACCEPT_MARGIN = 0.02
"""The actor's acceptance margin from a cloud without camera views (`learned.refiner.model.refine`'s
min_gain: a step is kept only where the ensemble's mean critic rises by more than this), chosen on
the selection holdout from the whole cloud (`benchmarks/actor_tuning.py`, the proxy's best 16 of
64 verified on 39 objects: any strict gain moved 584 of 622 verified candidates, fixed 6 and
broke 7, -0.1 points; 0.02 moved 24, fixed 3 and broke none, +0.5). See `accept_margin`."""


def accept_margin(views: tuple[DepthView, ...]) -> float:
    """The deployable path's acceptance margin for a cloud with the cameras' ``views`` (empty where
    none are known): `ACCEPT_MARGIN` without views, 0 (any strict gain, the paper's rule) with them.
    Chosen per cloud kind on the selection holdout (`benchmarks/verify_budget_sr.py --split
    selection --objects 39 [--cloud ...]`, merged ranking, on - off at k = 1, 2, 4, 8 in points):
    from one view the strict rule +0.3 / +1.0 / +1.6 / +1.3, the margin +0.0 / +0.3 / +0.3 / +0.0;
    from two views strict +0.0 / +0.3 / +0.6 / +1.3, the margin +0.0 / +0.3 / +0.3 / +0.6 (from views
    the hand closes at candidates that reach into the side the camera never saw, and the strict
    actor moves some of them out); from the whole cloud strict +0.0 / +0.0 / +0.0 / -0.6, the
    margin +0.0 at every k."""
    return 0.0 if views else ACCEPT_MARGIN


@dataclasses.dataclass(frozen=True)
class VerificationSplit:
    """Candidates (n, 29) split for a verification budget: ``to_verify`` (k' <= k, the proxy's
    best of those that pass the cloud's pre-check), ``unverified`` (the other passing ones, in
    the proxy's order) and ``failed`` (the rest, in the base order); ``proxy`` the proxy's
    score of ``to_verify`` then ``unverified``."""

    to_verify: np.ndarray
    unverified: np.ndarray
    failed: np.ndarray
    proxy: np.ndarray


def split_for_verification(candidates: np.ndarray, points_O: np.ndarray, normals_O: np.ndarray, hand: HandSpec,
                           budget: int, protocol: ProtocolConfig | None = None,
                           views: tuple[DepthView, ...] = (), contact_weight: float = 0.0,
                           completion_allowance: float | None = COMPLETION_ALLOWANCE) -> VerificationSplit:
    """Step 2 of the module doc for candidates (n, 29) in the base order; ``budget`` is k;
    ``views`` the cameras' depth views in O, where known (the pre-check stand-in reads them);
    ``contact_weight`` adds that times each passing candidate's contact coverage
    (`CloudPreCheck.coverage`) to its proxy score (0 as shipped, `BudgetedTactileRefined`);
    ``completion_allowance`` is the stand-in's (`CloudPreCheck.of_cloud`)."""
    if budget < 1:
        raise ValueError(f"verification budget k = {budget}: verify at least one candidate")
    protocol = protocol if protocol is not None else ProtocolConfig()
    precheck = CloudPreCheck.of_cloud(hand, points_O, normals_O, protocol, views, completion_allowance)
    depths, coverage = precheck.depths_and_coverage(candidates)
    passed = passes_penetration(depths, precheck.protocol)
    proxy, _ = load_refiner(PROXY_WEIGHTS)
    cloud = shipped_model(anchored=False).object_feature(points_O)
    score = critic_score(proxy, candidates[passed], None, cloud)[0] if passed.any() else np.zeros(0)
    score = score + contact_weight * coverage[passed]
    order = np.argsort(-score, kind="stable")
    passing = candidates[passed][order]
    return VerificationSplit(passing[:budget], passing[budget:], candidates[~passed], score[order])


class BudgetedTactileRefined(TactileRefinedMethod):
    """The module doc's method with budget ``verify`` (k), the actor on or off, and the actor's
    acceptance ``margin`` (None: `accept_margin` of the request's views; 0: any strict gain, the
    paper's rule)."""

    base, weights = "palm-diffusion", REFINER_WEIGHTS[0]
    from_cloud_with_hand = True
    verify: int
    actor: bool = True
    margin: float | None = None
    contact_weight: float = 0.0
    """The contact-coverage term's weight on the critics' scores (`split_for_verification`,
    `refine_split`); 0 as shipped, another weight a candidate (`benchmarks/verify_budget_sr.py
    --contact-weight`, on the selection holdout)."""
    completion_allowance: float | None = COMPLETION_ALLOWANCE
    """The pre-check stand-in's allowance on the learned completion from views, for the base
    method's ranking, the split and the refined grasps (`CloudPreCheck`; None: without it)."""
    complete_views: bool = True
    """Whether the base method plans on the completed cloud from views (`DiffusionMethod.complete_views`)."""

    def load_weights(self):
        """The full pipeline's weights and the proxy's."""
        return tuple(dict.fromkeys([*super().load_weights(), PROXY_WEIGHTS]))

    def propose(self, request: GraspRequest) -> RankedGrasps:
        if request.verifier is None:
            raise ValueError(f"{self.name}: needs a hand to close at its candidates (a verifier, or the "
                             f"diagram's verification: `palmgrasp pick`)")
        if not 1 <= self.verify <= request.num_candidates:
            raise ValueError(f"{self.name}: verification budget k = {self.verify}: must be 1 to the candidate "
                             f"budget {request.num_candidates}")
        start = time.perf_counter()
        from_cloud = dataclasses.replace(request, verifier=None, num_grasps=request.num_candidates)
        base = make_method(self.base)
        base.completion_allowance, base.complete_views = self.completion_allowance, self.complete_views
        candidates = base.propose(from_cloud).q
        split = split_for_verification(candidates, request.points_O, request.normals_O, request.hand, self.verify,
                                       views=request.views, contact_weight=self.contact_weight,
                                       completion_allowance=self.completion_allowance)
        base_s = time.perf_counter() - start
        verified = [settle_close(request.verifier, q, precheck=False) for q in split.to_verify]
        verify_s = time.perf_counter() - start - base_s
        ranked, self.stats = refine_split(split, verified, request.points_O, request.normals_O, request.hand,
                                          request.num_grasps, self.actor, views=request.views, min_gain=self.margin,
                                          contact_weight=self.contact_weight,
                                          completion_allowance=self.completion_allowance)
        self.stats.base_s, self.stats.verify_s = base_s, verify_s
        return ranked


def refine_split(split: VerificationSplit, verified: list, points_O, normals_O, hand: HandSpec, num_grasps: int,
                 actor: bool = True, protocol: ProtocolConfig | None = None, ranking: str = RANKING,
                 views: tuple[DepthView, ...] = (), min_gain: float | None = None,
                 contact_weight: float = 0.0, completion_allowance: float | None = COMPLETION_ALLOWANCE
                 ) -> tuple[RankedGrasps, RefinementStats]:
    """Step 3 of the module doc: ``verified`` holds the signature read at each of
    ``split.to_verify`` (a `VerifiedGrasp`, or None where none was read); a refined grasp is
    kept where it passes the cloud's pre-check stand-in (with the ``views``). ``ranking``
    "verified-first" puts every verified candidate before the unverified ones; "merged" ranks
    both by their critic's lower confidence bound, the tactile critic's for a verified one and
    the proxy's for the rest, so a verified candidate the hand found wanting gives way.
    ``min_gain``: the actor's acceptance margin (`learned.refiner.model.refine`; None:
    `accept_margin` of the ``views``). ``contact_weight``: the split's (its proxy scores carry
    the term), added to the merged ranking's tactile scores at each verified grasp as it
    stands after refinement. ``completion_allowance``: the stand-in's (`CloudPreCheck.of_cloud`)."""
    if ranking not in RANKINGS:
        raise ValueError(f"refine_split: ranking '{ranking}': one of {RANKINGS}")
    min_gain = accept_margin(views) if min_gain is None else min_gain
    protocol = protocol if protocol is not None else ProtocolConfig()
    refiner, encoder = load_refiner(REFINER_WEIGHTS[0])
    good = np.array([v is not None and v.precheck_failure is None for v in verified], dtype=bool)
    precheck = CloudPreCheck.of_cloud(hand, points_O, normals_O, protocol, views, completion_allowance)
    unverified, failed = split.unverified, np.concatenate([split.to_verify[~good], split.failed])
    if ranking == "verified-first":
        return refine_verified(refiner, encoder, split.to_verify, verified, good, points_O, hand, num_grasps,
                               precheck.passes, actor=actor, rest=np.concatenate([unverified, failed]),
                               min_gain=min_gain)
    ranked, stats = refine_verified(refiner, encoder, split.to_verify, verified, good, points_O, hand,
                                    int(good.sum()), precheck.passes, actor=actor, rest=np.zeros((0, 29)),
                                    min_gain=min_gain)
    proxy = split.proxy[len(split.to_verify):]
    tactile = ranked.scores + (contact_weight * precheck.coverage(ranked.q) if contact_weight and len(ranked.q) else 0)
    score = np.concatenate([tactile, proxy, np.full(len(failed), -np.inf)])
    order = np.argsort(-score[: len(score) - len(failed)], kind="stable")
    order = np.concatenate([order, np.arange(len(order), len(score))])[:num_grasps]  # the failed ones last
    q_all = np.concatenate([ranked.q, unverified, failed])[order]
    scores = score[order]
    unscored = np.full(len(unverified) + len(failed), np.nan)
    details = {name: np.concatenate([values, unscored])[order] for name, values in ranked.details.items()}
    return RankedGrasps(q_all, scores, details), stats


class TactileRefinedK1(BudgetedTactileRefined):
    description = "the deployable pipeline: palm-diffusion from the cloud, the no-tactile critic's best one verified"
    verify = 1


class TactileRefinedK2(BudgetedTactileRefined):
    description = "the deployable pipeline: palm-diffusion from the cloud, the no-tactile critic's best 2 verified"
    verify = 2


class TactileRefinedK4(BudgetedTactileRefined):
    description = "the deployable pipeline: palm-diffusion from the cloud, the no-tactile critic's best 4 verified"
    verify = 4


class TactileRefinedK8(BudgetedTactileRefined):
    description = "the deployable pipeline: palm-diffusion from the cloud, the no-tactile critic's best 8 verified"
    verify = 8
