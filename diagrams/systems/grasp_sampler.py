"""The grasp diffusion sampler as a LeafSystem: a point cloud and its anchor scores in,
candidate grasps out."""

from __future__ import annotations

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from learned.grasp_diffusion import GraspDiffusion


class GraspSampler(LeafSystem):
    """K·M candidate grasps q of an object from a `GraspDiffusion` model (paper II-C).

    .. pydrake_system::

        name: GraspSampler
        input_ports:
        - object.points
        - object.normals
        - object.anchor_scores
        output_ports:
        - grasp.candidates

    ``object.points`` and ``object.normals`` are the cloud p_OQ and its outward unit normals in
    the object frame O, abstract (N, 3) numpy arrays; ``object.anchor_scores`` (N,) are the
    Where2Grasp scores (e.g. from `AnchorField`; the unanchored model ignores them and the
    port may stay unconnected). ``grasp.candidates`` is an abstract (K·M, 29) array of grasps
    q = (p_OH, 6-D rotation, 20 joint angles), K anchors times M grasps per anchor. The output
    is a function of the inputs: every evaluation draws from a generator seeded with ``seed``.
    Bad input (a cloud of the wrong shape, K or M of zero) raises ValueError naming it.
    """

    def __init__(self, model: GraspDiffusion, num_anchors: int, grasps_per_anchor: int, seed: int = 0):
        super().__init__()
        if num_anchors <= 0 or grasps_per_anchor <= 0:
            raise ValueError(f"GraspSampler: num_anchors K = {num_anchors} and grasps_per_anchor M = "
                             f"{grasps_per_anchor} must both be positive")
        self._model = model.eval()
        self._K, self._M, self._seed = num_anchors, grasps_per_anchor, seed
        empty = AbstractValue.Make(np.zeros((0, 3)))
        self.DeclareAbstractInputPort("object.points", empty)
        self.DeclareAbstractInputPort("object.normals", empty)
        self.DeclareAbstractInputPort("object.anchor_scores", AbstractValue.Make(np.zeros(0)))
        self.DeclareAbstractOutputPort("grasp.candidates", lambda: AbstractValue.Make(np.zeros((0, 29))),
                                       self._calc_candidates)

    def candidates(self, points_O, normals_O, scores=None) -> np.ndarray:
        """q (K·M, 29) for one cloud, as the output port computes it."""
        generator = torch.Generator().manual_seed(self._seed)
        samples = self._model.sample(points_O, normals_O, scores, self._K, self._M, generator)
        return samples.q.double().cpu().numpy()

    def _calc_candidates(self, context, output):
        scores_port = self.GetInputPort("object.anchor_scores")
        scores = scores_port.Eval(context) if scores_port.HasValue(context) else None
        if scores is None and self._model.config.anchored:
            raise ValueError("GraspSampler: object.anchor_scores must be connected for the palm-anchored model")
        output.set_value(self.candidates(self.GetInputPort("object.points").Eval(context),
                                         self.GetInputPort("object.normals").Eval(context), scores))
