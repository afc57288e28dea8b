"""The force-closure grasp method: DexGraspNet-style annealed optimisation of the candidates
(`diagrams.methods.force_closure`), ranked by their own total energy (score = -E)."""

from __future__ import annotations

import numpy as np
import torch

from diagrams.methods.force_closure import ForceClosureConfig, optimize_grasps
from diagrams.methods.interface import GraspMethod, GraspRequest, RankedGrasps
from object_models.sdf_torch import TorchSdf


class ForceClosureMethod(GraspMethod):
    """Optimises `num_candidates` grasps against the request's SDF (``needs_geometry``) and
    returns the `num_grasps` of least energy; the torch generator is seeded from the request's rng."""

    description = "DexGraspNet-style annealed force-closure optimisation against the object's SDF"
    needs_geometry = True

    def __init__(self, config: ForceClosureConfig | None = None, device=None):
        self.config = config if config is not None else ForceClosureConfig()
        self.device = device

    def propose(self, request: GraspRequest) -> RankedGrasps:
        if request.geometry is None:
            raise ValueError("force-closure: the request carries no object geometry (the method needs_geometry)")
        generator = torch.Generator().manual_seed(int(request.rng.integers(2**63 - 1)))
        sdf = TorchSdf.from_grid(request.geometry.sdf, device=self.device, name="the request's object")
        result = optimize_grasps(request.hand, sdf, request.points_O, request.normals_O, request.num_candidates,
                                 generator, self.config)
        scores = -result.energy.double().cpu().numpy()
        order = np.argsort(-scores, kind="stable")[: request.num_grasps]
        return RankedGrasps(result.q.double().cpu().numpy()[order], scores[order])
