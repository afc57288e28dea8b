"""The protocol's hold load (simulation only): the object's weight, on once the hand has closed."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import LeafSystem

from diagrams.protocol.closer import Phase

_CLOSED = int(Phase.CLOSED)


class HoldLoad(LeafSystem):
    """Applies the object's weight m*g at its centre of mass along ``hold.direction_W`` while
    ``closer.status`` reports the hand closed (protocol v1, phase 4); nothing before.

    .. pydrake_system::

        name: HoldLoad
        input_ports:
        - closer.status
        - hold.direction_W
        output_ports:
        - object.applied_force

    ``closer.status`` is the `HandCloser`'s [phase, closed_at]; ``hold.direction_W`` the unit
    direction of the load in W (3; the disturbance test's six directions of O, expressed in
    W). ``object.applied_force`` is a list of ``ExternallyAppliedSpatialForce`` for the plant
    (the station's ``object.applied_force`` input). On hardware the load is the world's:
    this system exists only in simulation.
    """

    def __init__(self, object_body_index, weight: float):
        super().__init__()
        self._body_index, self.weight = object_body_index, float(weight)
        self.DeclareVectorInputPort("closer.status", 2)
        self.DeclareVectorInputPort("hold.direction_W", 3)
        self.DeclareAbstractOutputPort("object.applied_force",
                                       lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[float]()]),
                                       self._calc, {self.all_input_ports_ticket()})

    def _calc(self, context, output):
        if self.GetInputPort("closer.status").Eval(context)[0] != _CLOSED:
            output.set_value([])
            return
        output.set_value(hold_force(self._body_index, self.weight, self.GetInputPort("hold.direction_W").Eval(context)))


def hold_force(object_body_index, weight: float, direction_W) -> list:
    """The hold load as the plant's ``applied_spatial_force`` input: ``weight`` (N) along the
    unit ``direction_W`` at the object's centre of mass (its body origin)."""
    force = ExternallyAppliedSpatialForce_[float]()
    force.body_index = object_body_index
    force.p_BoBq_B = np.zeros(3)
    force.F_Bq_W = SpatialForce(tau=np.zeros(3), f=float(weight) * np.asarray(direction_W, dtype=float))
    return [force]
