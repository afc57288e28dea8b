"""The grasp diffusion methods for ``palmgrasp eval``, ranked without tactile feedback:

- ``palm-diffusion``: the palm-anchored hierarchical generator (paper II-C; the "w/o Tactile
  Refine" row): Where2Grasp scores the cloud, K = ceil(budget / M) anchors are drawn by
  softmax(beta s), M grasps each; score = s_anchor - w_pen depth + w_c coverage for a grasp
  that passes the pre-check, s_anchor - w_pen depth - 1 for one that does not.
- ``diffusion-unanchored``: the same denoiser with neither anchor conditioning nor hierarchy
  (DexDiffuser-like); the same score without s_anchor.

Both project every sampled grasp out of the object before ranking it
(`diagrams.methods.grasp_projection`, `PROJECTION`): a few gradient steps on the penetration of the
hand into the object, whose signed distance they take from the cloud alone (`CloudDistance`),
as a real camera's cloud allows, and, where the request carries its cameras' depth views, out of
the space they never saw (`learned.points.free_space`). From views they plan on the cloud the
learned view completion completes (`diagrams.methods.completed_cloud`): Where2Grasp, the sampler,
the projection and the coverage read it, the stand-in the seen cloud.

depth is the pre-check penetration at q from the request's verifier (protocol phase 1,
which a method may run), or from a cloud alone the pre-check's stand-in (`CloudPreCheck`, whose
signed distance the winding number signs, or with the cameras' views their free space and the
learned view completion); a grasp the pre-check would reject ranks below every other.
coverage is how many of the hand's capsule spheres come near the cloud's surface
(`CloudPreCheck.coverage`, from the cloud, also where the verifier gives the depth): how much of
the hand wraps the object (`CONTACT_WEIGHT`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np
import torch

from diagrams.methods.completed_cloud import completed_cloud
from diagrams.methods.grasp_projection import (
    COMPLETION_ALLOWANCE,
    CONTACT_GAP,
    CloudPreCheck,
    GraspProjection,
    ProjectionConfig,
    cloud_projection,
)
from diagrams.methods.interface import GraspMethod, GraspRequest, RankedGrasps
from diagrams.protocol.precheck import passes_penetration
from diagrams.station.config import ProtocolConfig
from hand_models import moved_grasps
from learned.diffusion.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.where2grasp.model import Where2Grasp

GRASPS_PER_ANCHOR = 8  # M
PENETRATION_WEIGHT = 10.0  # per metre
PROJECTION = ProjectionConfig()
CONTACT_WEIGHT = 0.05
"""w_c, per capsule sphere near the cloud (anchor scores lie in [0, 1]). Chosen on the selection
holdout: of palm-diffusion's 64 candidates from one view, every one rolled out, those passing the
stand-in held 57% with fewer than 4 such spheres and 82% with 12 or more; w_c from 0.02 to 1.0
gave the same SR within a point, and 0.05 lifted palm-diffusion's best 8 by 12.2 / 8.3 / 11.5
points (whole cloud / one view / two views; `benchmarks/partial_view_sr.py --split selection
--contact-weight`, docs/results.md)."""


@functools.lru_cache(maxsize=4)
def _model(directory: Path) -> GraspDiffusion:
    return GraspDiffusion.from_pretrained(directory)


@functools.lru_cache(maxsize=1)
def _where2grasp() -> Where2Grasp:
    return Where2Grasp.from_pretrained()


@dataclasses.dataclass
class GraspCandidates:
    """A sampled candidate budget: grasps q (n, 29) and each one's anchor point index (n,),
    -1 for the unanchored model."""

    q: np.ndarray
    anchor_index: np.ndarray


def sample_candidates(model: GraspDiffusion, points_O, normals_O, scores, num_candidates: int,
                      generator: torch.Generator, projection: GraspProjection | None = None) -> GraspCandidates:
    """``num_candidates`` grasps of ``model`` for one cloud: K = ceil(n / M) anchors, M each,
    each projected out of the object by ``projection`` when given."""
    samples = model.sample(points_O, normals_O, scores, math.ceil(num_candidates / GRASPS_PER_ANCHOR),
                           GRASPS_PER_ANCHOR, generator)
    q = samples.q[:num_candidates]
    if projection is not None:
        q = projection(q.to(projection.points_O))
    return GraspCandidates(q.double().cpu().numpy(), samples.anchor_index[:num_candidates].cpu().numpy())


def rank_candidates(candidates: GraspCandidates, scores, depth: np.ndarray, passed: np.ndarray,
                    num_grasps: int, coverage: np.ndarray | None = None, contact_weight: float = 0.0) -> RankedGrasps:
    """The best ``num_grasps`` by score = s_anchor - w_pen depth - [not passed] (anchored;
    ``scores`` None: the same without s_anchor), plus ``contact_weight`` times the ``coverage``
    (`CloudPreCheck.coverage`) of those that pass, where given; those that pass first, stable
    among equal scores. ``passed`` says which depths are within the pre-check's bound
    (`diagrams.protocol.precheck`). The coverage leaves the order of those that do not as it
    was, so a ranking that re-sorts the passing ones (the proxy's) sees the same rest."""
    passed = np.asarray(passed, dtype=bool)
    rank = -PENETRATION_WEIGHT * depth - ~passed
    if scores is not None:
        rank = rank + np.asarray(scores)[candidates.anchor_index]
    if coverage is not None:
        rank = rank + contact_weight * np.where(passed, np.asarray(coverage), 0)
    order = np.lexsort((-rank, ~passed))[:num_grasps]
    return RankedGrasps(candidates.q[order], rank[order])


def shipped_model(anchored: bool) -> GraspDiffusion:
    """The shipped palm-anchored or unanchored model (loaded once per process)."""
    return _model(ANCHORED_WEIGHTS if anchored else UNANCHORED_WEIGHTS)


class DiffusionMethod(GraspMethod):
    """Samples the candidate budget from a `GraspDiffusion` model and ranks it (see the module
    doc); from a cloud alone (no verifier), depth is the projection's cloud-based stand-in."""

    from_cloud = True

    weights: Path
    contact_weight: float = CONTACT_WEIGHT
    """The contact-coverage term's weight in `rank_candidates` (0: the ranking before it, as
    `benchmarks/partial_view_sr.py --contact-weight 0` measures it)."""
    completion_allowance: float | None = COMPLETION_ALLOWANCE
    """The stand-in's allowance on the learned completion's depth from views (`CloudPreCheck`;
    None: without the completion, as `benchmarks/partial_view_sr.py --no-completion` measures it)."""

    complete_views: bool = True
    """From views, plan on the cloud the learned view completion completes (`completed_cloud`, its
    frame at its centroid): the anchors, the samples, the projection and the coverage read it, the
    stand-in the seen cloud (False: the seen cloud throughout, as `benchmarks/partial_view_sr.py
    --seen-cloud` measures it)."""

    def load_weights(self) -> tuple[Path, ...]:
        model = _model(self.weights)
        return (self.weights, _where2grasp().weights_dir) if model.config.anchored else (self.weights,)

    def propose(self, request: GraspRequest) -> RankedGrasps:
        model = _model(self.weights)
        points, normals, views, p_OC = request.points_O, request.normals_O, request.views, np.zeros(3)
        completing = bool(views) and self.complete_views
        if completing:  # plan in the completed cloud's frame C, at its centroid
            points, normals = completed_cloud(points, normals, views)
            p_OC = points.mean(axis=0)
            points, views = points - p_OC, tuple(view.moved(p_OC) for view in views)
        scores = _where2grasp().predict(points) if model.config.anchored else None
        generator = torch.Generator().manual_seed(int(request.rng.integers(2**63 - 1)))
        projection = cloud_projection(request.hand, points, normals, PROJECTION, views=views)
        candidates = sample_candidates(model, points, normals, scores, request.num_candidates, generator, projection)
        candidates.q = moved_grasps(candidates.q, p_OC)
        precheck = None
        if request.verifier is None or (self.contact_weight and not completing):
            precheck = CloudPreCheck.of_cloud(request.hand, request.points_O, request.normals_O, ProtocolConfig(),
                                              request.views, self.completion_allowance)  # protocol v1's bound
        coverage = None
        if request.verifier is not None:
            depth = request.verifier.penetration(candidates.q)
            passed = request.verifier.passes(depth)
        elif completing:
            depth = precheck.depths(candidates.q)
            passed = passes_penetration(depth, precheck.protocol)
        else:
            depth, coverage = precheck.depths_and_coverage(candidates.q)
            passed = passes_penetration(depth, precheck.protocol)
        if self.contact_weight and coverage is None:
            if completing:  # the spheres near the completed cloud, its unseen side's too
                q_C = torch.as_tensor(moved_grasps(candidates.q, -p_OC)).to(projection.points_O)
                coverage = projection.spheres_near(q_C, CONTACT_GAP).cpu().numpy()
            else:
                coverage = precheck.coverage(candidates.q)
        return rank_candidates(candidates, scores, depth, passed, request.num_grasps, coverage, self.contact_weight)


class PalmDiffusionMethod(DiffusionMethod):
    description = ("Where2Grasp palm anchors, then palm and hand diffusion; ranked by anchor score, pre-check "
                   "depth and contact coverage")
    weights = ANCHORED_WEIGHTS


class UnanchoredDiffusionMethod(DiffusionMethod):
    description = "ablation: one-stage grasp diffusion without Where2Grasp anchors"
    weights = UNANCHORED_WEIGHTS
