"""The deployable pipeline's two learned steps around physical verification, as LeafSystems:
which candidates to close the hand at, and the refinement of what the hand reported."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.perception import PointCloud
from pydrake.systems.framework import LeafSystem

from diagrams.methods.budgeted import VerificationSplit, refine_split, split_for_verification
from diagrams.methods.interface import RankedGrasps
from diagrams.station.config import ProtocolConfig
from diagrams.systems.point_cloud import cloud_arrays, declare_views_input, views_input
from hand_models import GRASP_DIM, HandSpec

_EMPTY_Q = np.zeros((0, GRASP_DIM))
_EMPTY_SPLIT = VerificationSplit(_EMPTY_Q, _EMPTY_Q, _EMPTY_Q, np.zeros(0))


class VerificationChooser(LeafSystem):
    """The k candidates to verify, chosen by the stability proxy without closing the hand
    (`diagrams.methods.budgeted.split_for_verification`: the no-tactile critic's best of those
    that pass the cloud's pre-check).

    .. pydrake_system::

        name: VerificationChooser
        input_ports:
        - grasp.ranked
        - object.cloud
        - object.views (optional)
        output_ports:
        - verification.split
        - grasp.to_verify

    ``grasp.ranked`` is every candidate (a `RankedGrasps`, in the base order); ``object.cloud``
    the Drake ``PointCloud`` with normals in O; ``object.views`` its cameras' depth views in O,
    where known. ``verification.split`` is the
    `VerificationSplit`; ``grasp.to_verify`` its ``to_verify`` as a `RankedGrasps` (the proxy's
    scores). Both depend on the inputs only. A ``budget`` below 1 is a ValueError.
    """

    def __init__(self, hand: HandSpec, budget: int, protocol: ProtocolConfig):
        super().__init__()
        if budget < 1:
            raise ValueError(f"VerificationChooser: verification budget k = {budget}: verify at least one candidate")
        self._hand, self._budget, self._protocol = hand, int(budget), protocol
        self.DeclareAbstractInputPort("grasp.ranked", AbstractValue.Make(RankedGrasps(_EMPTY_Q, np.zeros(0))))
        self.DeclareAbstractInputPort("object.cloud", AbstractValue.Make(PointCloud()))
        declare_views_input(self)
        split = self.DeclareAbstractOutputPort("verification.split", lambda: AbstractValue.Make(_EMPTY_SPLIT),
                                               self._calc_split, {self.all_input_ports_ticket()})
        empty = RankedGrasps(_EMPTY_Q, np.zeros(0))
        self.DeclareAbstractOutputPort("grasp.to_verify", lambda: AbstractValue.Make(empty), self._calc_to_verify,
                                       {split.cache_entry().ticket()})

    def _calc_split(self, context, output):
        ranked = self.GetInputPort("grasp.ranked").Eval(context)
        points_O, normals_O = cloud_arrays(self.GetInputPort("object.cloud").Eval(context),
                                           "VerificationChooser object.cloud")
        output.set_value(split_for_verification(ranked.q, points_O, normals_O, self._hand, self._budget,
                                                self._protocol, views_input(self, context)))

    def _calc_to_verify(self, context, output):
        split = self.GetOutputPort("verification.split").Eval(context)
        output.set_value(RankedGrasps(split.to_verify, split.proxy[: len(split.to_verify)]))


class GraspRefiner(LeafSystem):
    """Refines the verified candidates on the signatures the hand reported and ranks them by the
    critic ensemble, then the unverified ones (`diagrams.methods.budgeted.refine_split`, as the
    ``tactile-refined-k*`` methods do).

    .. pydrake_system::

        name: GraspRefiner
        input_ports:
        - verification.split
        - verification.signatures
        - object.cloud
        - object.views (optional)
        output_ports:
        - grasp.refined

    ``verification.split`` is the chooser's `VerificationSplit`; ``verification.signatures`` the
    `VerifiedGrasp` read at each of its ``to_verify`` so far (`GraspVerification`: a candidate
    not yet verified counts as unverified); ``object.cloud`` the cloud in O and ``object.views``
    its cameras' depth views, where known. ``grasp.refined``
    is ``num_grasps`` `RankedGrasps`, best first; ``actor=False`` keeps each verified candidate
    as it is. The output depends on the inputs only.
    """

    def __init__(self, hand: HandSpec, num_grasps: int, protocol: ProtocolConfig, actor: bool = True):
        super().__init__()
        if num_grasps <= 0:
            raise ValueError(f"GraspRefiner: num_grasps must be positive, got {num_grasps}")
        self._hand, self._num_grasps, self._protocol, self._actor = hand, int(num_grasps), protocol, actor
        empty = RankedGrasps(_EMPTY_Q, np.zeros(0))
        self.DeclareAbstractInputPort("verification.split", AbstractValue.Make(_EMPTY_SPLIT))
        self.DeclareAbstractInputPort("verification.signatures", AbstractValue.Make(()))
        self.DeclareAbstractInputPort("object.cloud", AbstractValue.Make(PointCloud()))
        declare_views_input(self)
        self.DeclareAbstractOutputPort("grasp.refined", lambda: AbstractValue.Make(empty), self._calc,
                                       {self.all_input_ports_ticket()})

    def _calc(self, context, output):
        split = self.GetInputPort("verification.split").Eval(context)
        signatures = self.GetInputPort("verification.signatures").Eval(context)
        points_O, normals_O = cloud_arrays(self.GetInputPort("object.cloud").Eval(context), "GraspRefiner object.cloud")
        verified = [*signatures, *[None] * (len(split.to_verify) - len(signatures))]
        refined, _ = refine_split(split, verified, points_O, normals_O, self._hand, self._num_grasps, self._actor,
                                  self._protocol, views=views_input(self, context))
        output.set_value(refined)
