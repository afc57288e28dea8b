"""The grasp diffusion sampler as a LeafSystem: a point cloud and its anchor scores in,
candidate grasps out."""

from __future__ import annotations

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.perception import PointCloud
from pydrake.systems.framework import LeafSystem

from diagrams.methods.diffusion import PROJECTION, GraspCandidates, sample_candidates
from diagrams.methods.grasp_projection import cloud_projection
from diagrams.systems.point_cloud import cloud_arrays, declare_views_input, views_input
from hand_models import HandSpec
from learned.diffusion.grasp_diffusion import GraspDiffusion


class GraspSampler(LeafSystem):
    """``num_candidates`` candidate grasps of an object from a `GraspDiffusion` model (paper II-C),
    sampled and projected out of the object as the ``palm-diffusion`` method does it
    (`sample_candidates`, for ``hand``).

    .. pydrake_system::

        name: GraspSampler
        input_ports:
        - object.cloud
        - object.anchor_scores
        - object.views (optional)
        output_ports:
        - grasp.candidates

    ``object.cloud`` is a Drake ``PointCloud`` with normals in the object frame O;
    ``object.anchor_scores`` (N,) are the Where2Grasp scores (e.g. from `AnchorField`; the
    unanchored model ignores them and the port may stay unconnected); ``object.views`` the
    cameras' depth views in O, where known (`declare_views_input`). ``grasp.candidates`` is
    a `GraspCandidates`: q (n, 29) = (p_OH, 6-D rotation, 20 joint angles) and each grasp's
    anchor point index. The output is a function of the inputs alone (each evaluation draws
    from a torch generator seeded with ``seed``), so the model runs once per cloud. Bad input
    (a cloud without normals, a budget of zero) raises ValueError naming it.
    """

    def __init__(self, model: GraspDiffusion, hand: HandSpec, num_candidates: int, seed: int = 0):
        super().__init__()
        self._hand = hand
        if num_candidates <= 0:
            raise ValueError(f"GraspSampler: num_candidates must be positive, got {num_candidates}")
        self._model = model.eval()
        self._num_candidates, self._seed = int(num_candidates), int(seed)
        self.DeclareAbstractInputPort("object.cloud", AbstractValue.Make(PointCloud()))
        self.DeclareAbstractInputPort("object.anchor_scores", AbstractValue.Make(np.zeros(0)))
        declare_views_input(self)
        empty = GraspCandidates(np.zeros((0, 29)), np.zeros(0, dtype=np.int64))
        self.DeclareAbstractOutputPort("grasp.candidates", lambda: AbstractValue.Make(empty),
                                       self._calc_candidates, {self.all_input_ports_ticket()})

    @property
    def anchored(self) -> bool:
        return self._model.config.anchored

    def candidates(self, points_O, normals_O, scores=None, views=()) -> GraspCandidates:
        """The candidates of one cloud (and its cameras' ``views``), as the output port computes them."""
        generator = torch.Generator().manual_seed(self._seed)
        return sample_candidates(self._model, points_O, normals_O, scores, self._num_candidates, generator,
                                 cloud_projection(self._hand, points_O, normals_O, PROJECTION, views=views))

    def _calc_candidates(self, context, output):
        scores_port = self.GetInputPort("object.anchor_scores")
        scores = scores_port.Eval(context) if scores_port.HasValue(context) else None
        if scores is None and self.anchored:
            raise ValueError("GraspSampler: object.anchor_scores must be connected for the palm-anchored model")
        points_O, normals_O = cloud_arrays(self.GetInputPort("object.cloud").Eval(context), "GraspSampler object.cloud")
        output.set_value(self.candidates(points_O, normals_O, scores if self.anchored else None,
                                         views_input(self, context)))
