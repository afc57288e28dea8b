"""The tactile refiner as a LeafSystem: the pipeline's refiner slot."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.perception import PointCloud
from pydrake.systems.framework import LeafSystem

from diagrams.methods.interface import RankedGrasps
from diagrams.methods.refined import RefinementStats, load_refiner, refine_candidates
from diagrams.protocol.verifier import GraspVerifier
from diagrams.systems.point_cloud import cloud_arrays
from hand_models import GRASP_DIM, HandSpec


class GraspRefiner(LeafSystem):
    """Verifies, embeds and refines ranked candidates and ranks them again by the refiner's
    critic ensemble (`diagrams.methods.refined.refine_candidates`, as the ``tactile-refined``
    methods do).

    .. pydrake_system::

        name: GraspRefiner
        input_ports:
        - grasp.ranked
        - object.cloud
        output_ports:
        - grasp.refined

    ``grasp.ranked`` is a `RankedGrasps` (every candidate to consider, in the base order, e.g.
    from `GraspRanker`); ``object.cloud`` the Drake ``PointCloud`` with normals in O that the
    object feature is read from; ``grasp.refined`` a `RankedGrasps` of ``num_grasps``, best
    first. ``weights`` is a saved refiner (with the shipped encoder it reads); ``verifier``
    runs the settle-close that gives each candidate's tactile signature. The output depends
    on the inputs only; `stats` holds what its last evaluation did.
    """

    def __init__(self, weights, verifier: GraspVerifier, hand: HandSpec, num_grasps: int):
        super().__init__()
        if num_grasps <= 0:
            raise ValueError(f"GraspRefiner: num_grasps must be positive, got {num_grasps}")
        self._refiner, self._encoder = load_refiner(weights)
        self._verifier, self._hand, self._num_grasps = verifier, hand, int(num_grasps)
        self.stats = RefinementStats()
        empty = RankedGrasps(np.zeros((0, GRASP_DIM)), np.zeros(0))
        self.DeclareAbstractInputPort("grasp.ranked", AbstractValue.Make(empty))
        self.DeclareAbstractInputPort("object.cloud", AbstractValue.Make(PointCloud()))
        self.DeclareAbstractOutputPort("grasp.refined", lambda: AbstractValue.Make(empty), self._calc,
                                       {self.all_input_ports_ticket()})

    def _calc(self, context, output):
        ranked = self.GetInputPort("grasp.ranked").Eval(context)
        points_O, _ = cloud_arrays(self.GetInputPort("object.cloud").Eval(context), "GraspRefiner object.cloud")
        refined, self.stats = refine_candidates(self._refiner, self._encoder, self._verifier, ranked.q, points_O,
                                                self._hand, self._num_grasps)
        output.set_value(refined)
