"""The grasp diffusion methods for ``palmgrasp eval``, ranked without tactile feedback:

- ``palm-diffusion``: the palm-anchored hierarchical generator (paper II-C; the "w/o Tactile
  Refine" row): Where2Grasp scores the cloud, K = ceil(budget / M) anchors are drawn by
  softmax(beta s), M grasps each; score = s_anchor - w_pen depth - [depth > 5 mm].
- ``diffusion-unanchored``: the same denoiser with neither anchor conditioning nor hierarchy
  (DexDiffuser-like); score = -w_pen depth - [depth > 5 mm].

depth is the pre-check penetration at q (protocol phase 1, which a method may run); a grasp
the pre-check would reject ranks below every other.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import torch

from diagrams.methods.interface import GraspMethod, GraspRequest, RankedGrasps
from diagrams.methods.precheck import penetration_depths
from learned.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.where2grasp import Where2Grasp

GRASPS_PER_ANCHOR = 8  # M
PENETRATION_WEIGHT = 10.0  # per metre
MAX_PENETRATION = 0.005  # m, the protocol's pre-check bound


@functools.lru_cache(maxsize=4)
def _model(directory: Path) -> GraspDiffusion:
    return GraspDiffusion.from_pretrained(directory)


@functools.lru_cache(maxsize=1)
def _where2grasp() -> Where2Grasp:
    return Where2Grasp.from_pretrained()


class DiffusionMethod(GraspMethod):
    """Samples the candidate budget from a `GraspDiffusion` model and ranks it (see the module doc)."""

    weights: Path

    def propose(self, request: GraspRequest) -> RankedGrasps:
        model = _model(self.weights)
        anchored = model.config.anchored
        scores = _where2grasp().predict(request.points_O) if anchored else None
        generator = torch.Generator().manual_seed(int(request.rng.integers(2**63 - 1)))
        n = request.num_candidates
        samples = model.sample(request.points_O, request.normals_O, scores, math.ceil(n / GRASPS_PER_ANCHOR),
                               GRASPS_PER_ANCHOR, generator)
        q = samples.q[:n].double().numpy()
        depth = penetration_depths(request, q)
        rank = -PENETRATION_WEIGHT * depth - (depth > MAX_PENETRATION)
        if anchored:
            rank = rank + scores[samples.anchor_index[:n].numpy()]
        order = np.argsort(-rank, kind="stable")[: request.num_grasps]
        return RankedGrasps(q[order], rank[order])


class PalmDiffusionMethod(DiffusionMethod):
    weights = ANCHORED_WEIGHTS


class UnanchoredDiffusionMethod(DiffusionMethod):
    weights = UNANCHORED_WEIGHTS
