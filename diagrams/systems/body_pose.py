"""Selects one body's pose from the plant's body-poses port."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem


class BodyPoseSelector(LeafSystem):
    """Outputs X_WB of one body, taken from MultibodyPlant's ``body_poses`` output.

    .. pydrake_system::

        name: BodyPoseSelector
        input_ports:
        - body_poses
        output_ports:
        - pose
    """

    def __init__(self, body_index):
        super().__init__()
        self._body_index = int(body_index)
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("pose", lambda: AbstractValue.Make(RigidTransform()), self._calc)

    def _calc(self, context, output):
        output.set_value(self.get_input_port().Eval(context)[self._body_index])
