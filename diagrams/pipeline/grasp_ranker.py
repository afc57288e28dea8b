"""Ranks candidate grasps as the diffusion methods do, and picks the one to execute."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.perception import PointCloud
from pydrake.systems.framework import LeafSystem

from diagrams.methods.diffusion import CONTACT_WEIGHT, GraspCandidates, rank_candidates
from diagrams.methods.grasp_projection import CloudPreCheck
from diagrams.methods.interface import RankedGrasps
from diagrams.protocol.precheck import PreCheck, passes_penetration
from diagrams.station.config import ProtocolConfig
from diagrams.systems.point_cloud import cloud_arrays, declare_views_input, views_input
from hand_models import GRASP_DIM, HandSpec


class GraspRanker(LeafSystem):
    """The best ``num_grasps`` candidates by the score of the diffusion methods
    (`rank_candidates`: anchor score, pre-check penetration, ``contact_weight`` times the contact
    coverage on the cloud).

    .. pydrake_system::

        name: GraspRanker
        input_ports:
        - grasp.candidates
        - object.anchor_scores (optional: unconnected for the unanchored model)
        - object.cloud
        - object.views (optional)
        output_ports:
        - grasp.ranked

    ``grasp.candidates`` is a `GraspCandidates`; ``grasp.ranked`` a `RankedGrasps`, best first.
    ``precheck`` is the object's `PreCheck` (its model, as the methods' phase-1 pre-check reads
    it) or, None where no model is known, the pre-check's stand-in from ``object.cloud`` (a Drake
    ``PointCloud`` with normals in O, and the cameras' ``object.views`` where known;
    `CloudPreCheck`, bound by ``protocol``), as palm-diffusion ranks from a cloud alone. The
    coverage is the stand-in's (`CloudPreCheck.coverage`) with either ``precheck``, as the
    methods rank. The output depends on the inputs only.
    """

    def __init__(self, precheck: PreCheck | None, num_grasps: int, hand: HandSpec, protocol: ProtocolConfig,
                 contact_weight: float = CONTACT_WEIGHT):
        super().__init__()
        if num_grasps <= 0:
            raise ValueError(f"GraspRanker: num_grasps must be positive, got {num_grasps}")
        self._precheck, self._num_grasps, self._hand, self._protocol = precheck, int(num_grasps), hand, protocol
        self._contact_weight = float(contact_weight)
        empty = GraspCandidates(np.zeros((0, GRASP_DIM)), np.zeros(0, dtype=np.int64))
        self.DeclareAbstractInputPort("grasp.candidates", AbstractValue.Make(empty))
        self.DeclareAbstractInputPort("object.anchor_scores", AbstractValue.Make(np.zeros(0)))
        self.DeclareAbstractInputPort("object.cloud", AbstractValue.Make(PointCloud()))
        declare_views_input(self)
        self.DeclareAbstractOutputPort(
            "grasp.ranked", lambda: AbstractValue.Make(RankedGrasps(np.zeros((0, GRASP_DIM)), np.zeros(0))),
            self._calc, {self.all_input_ports_ticket()})

    def _calc(self, context, output):
        candidates = self.GetInputPort("grasp.candidates").Eval(context)
        scores_port = self.GetInputPort("object.anchor_scores")
        scores = scores_port.Eval(context) if scores_port.HasValue(context) else None
        stand_in = None
        if self._precheck is None or self._contact_weight:
            cloud = self.GetInputPort("object.cloud").Eval(context)
            points_O, normals_O = cloud_arrays(cloud, "GraspRanker object.cloud")
            stand_in = CloudPreCheck.of_cloud(self._hand, points_O, normals_O, self._protocol,
                                              views_input(self, context))
        if self._precheck is not None:
            precheck, depth = self._precheck, self._precheck.depths(candidates.q)
            coverage = stand_in.coverage(candidates.q) if self._contact_weight else None
        else:
            precheck, (depth, coverage) = stand_in, stand_in.depths_and_coverage(candidates.q)
        output.set_value(rank_candidates(candidates, scores, depth, passes_penetration(depth, precheck.protocol),
                                         self._num_grasps, coverage, self._contact_weight))


class GraspSelector(LeafSystem):
    """The grasp to execute: entry ``rank`` (0: the best) of a ranked list.

    .. pydrake_system::

        name: GraspSelector
        input_ports:
        - grasp.ranked
        output_ports:
        - grasp.q
        - hand.preshape

    ``grasp.ranked`` is a `RankedGrasps` (from `GraspRanker`); ``grasp.q`` the selected q (29)
    = (p_OH, 6-D rotation, theta) and ``hand.preshape`` its joint angles theta (20), for the
    `HandCloser`. Fewer ranked grasps than ``rank + 1`` is a ValueError naming the port.
    """

    def __init__(self, rank: int = 0, num_joints: int = GRASP_DIM - 9):
        super().__init__()
        self._rank = int(rank)
        self.DeclareAbstractInputPort("grasp.ranked", AbstractValue.Make(
            RankedGrasps(np.zeros((0, GRASP_DIM)), np.zeros(0))))
        self.DeclareVectorOutputPort("grasp.q", GRASP_DIM, self._calc_q, {self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort("hand.preshape", num_joints, self._calc_preshape, {self.all_input_ports_ticket()})

    def selected(self, context) -> np.ndarray:
        ranked = self.get_input_port().Eval(context)
        if len(ranked.q) <= self._rank:
            raise ValueError(f"GraspSelector grasp.ranked: {len(ranked.q)} grasps, none at rank {self._rank}")
        return ranked.q[self._rank]

    def _calc_q(self, context, output):
        output.SetFromVector(self.selected(context))

    def _calc_preshape(self, context, output):
        output.SetFromVector(self.selected(context)[9:])
