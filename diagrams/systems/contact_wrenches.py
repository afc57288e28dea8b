"""The net contact wrench on each tactile link, from the plant's contact results."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem


class LinkContactWrenches(LeafSystem):
    """Sums every point contact force on each of the given links into one wrench per link.

    Output ``hand.contact_wrenches`` is a (num_links * 6) vector, link after link in the order
    given: [tau_LLo_L (3), f_L (3)], the moment about the link origin Lo and the force,
    both expressed in the link frame L. It reads contact results only: nothing it outputs
    feeds the plant.

    .. pydrake_system::

        name: LinkContactWrenches
        input_ports:
        - contact_results
        - body_poses
        output_ports:
        - hand.contact_wrenches
    """

    def __init__(self, link_body_indices):
        super().__init__()
        self._rows = {int(index): row for row, index in enumerate(link_body_indices)}
        self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("hand.contact_wrenches", 6 * len(self._rows), self._calc)

    def _calc(self, context, output):
        contacts = self.GetInputPort("contact_results").Eval(context)
        X_WB = self.GetInputPort("body_poses").Eval(context)
        wrenches = np.zeros((len(self._rows), 6))
        for i in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(i)
            f_Bc_W = info.contact_force()  # on body B at the contact point; -f_Bc_W on body A
            for body_index, f_W in ((int(info.bodyB_index()), f_Bc_W), (int(info.bodyA_index()), -f_Bc_W)):
                row = self._rows.get(body_index)
                if row is None:
                    continue
                X_WL = X_WB[body_index]
                R_LW = X_WL.rotation().inverse()
                p_LoC_W = info.contact_point() - X_WL.translation()
                wrenches[row, :3] += R_LW @ np.cross(p_LoC_W, f_W)
                wrenches[row, 3:] += R_LW @ f_W
        output.SetFromVector(wrenches.reshape(-1))
