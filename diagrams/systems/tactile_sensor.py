"""The whole-hand tactile sensor: a read-only LeafSystem over the force field of
`diagrams.systems.skin_field`, one reading of all 16 sensors per evaluation."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from diagrams.systems.skin_field import TactileConfig, pressure_from_poses, tactile_from_poses
from hand_models import HandSpec
from hand_models.tactile_layout import TactileLayout
from learned.tactile.reading import TactileReading
from object_models import SdfGrid
from object_models.sdf_torch import TorchSdf


class TactileSensor(LeafSystem):
    """Taxel pressures and contact normals of the hand's 16 tactile links against one object.

    .. pydrake_system::

        name: TactileSensor
        input_ports:
        - body_poses
        - object.pose
        output_ports:
        - hand.tactile
        - hand.tactile_pressure

    ``body_poses`` is MultibodyPlant's body-poses output (X_WB by body index); the sensor
    takes X_WL of the tactile links at ``body_indices`` (one per link of ``layout``, in its
    order). ``object.pose`` is X_WO. ``hand.tactile`` is a `TactileReading`: every taxel
    through one SDF query of the object's grid (``tactile_from_poses``), with the skin model
    of ``config``; ``hand.tactile_pressure`` is the same reading's pressures as a vector (T,),
    for logging and publishing (computed on its own, from one SDF sample per taxel, so reading
    the pressures does not pay for the normals, and with numpy on the grid itself: the
    cheapest path for one environment, the closer's read at every update until first contact).
    The sensor reads geometry only; nothing it outputs acts on the plant.
    """

    def __init__(self, hand_spec: HandSpec, layout: TactileLayout, sdf_grid: SdfGrid | None,
                 body_indices: Sequence, config: TactileConfig | None = None, object_id: str = "object"):
        super().__init__()
        config = config if config is not None else TactileConfig()
        config.check()
        if layout.link_names != hand_spec.tactile_links:
            raise ValueError(f"TactileSensor: the layout's links {list(layout.link_names)} are not hand "
                             f"'{hand_spec.name}''s tactile_links {list(hand_spec.tactile_links)}")
        if len(body_indices) != len(layout.links):
            raise ValueError(f"TactileSensor: body_indices has {len(body_indices)} entries, expected one per "
                             f"tactile link ({len(layout.links)})")
        self._layout, self._config = layout, config
        self._body_indices = [int(i) for i in body_indices]
        self._sdf = TorchSdf.from_grid(sdf_grid, device=config.device, dtype=torch.float64, name=object_id)
        self._grid = sdf_grid
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractInputPort("object.pose", AbstractValue.Make(RigidTransform()))
        T = layout.num_taxels
        empty = TactileReading.from_taxels(layout, np.zeros(T), np.zeros((T, 3)))
        self.DeclareAbstractOutputPort("hand.tactile", lambda: AbstractValue.Make(empty), self._calc,
                                       {self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort("hand.tactile_pressure", T, self._calc_pressure, {self.all_input_ports_ticket()})

    def _X_OL(self, context) -> np.ndarray:
        """(1, 16, 4, 4): each tactile link's pose in the object frame O."""
        X_WB = self.GetInputPort("body_poses").Eval(context)
        X_OW = self.GetInputPort("object.pose").Eval(context).inverse().GetAsMatrix4()
        return (X_OW @ np.stack([X_WB[i].GetAsMatrix4() for i in self._body_indices]))[None]

    def _calc_pressure(self, context, output):
        # The same values as the reading's pressures, without the normals' extra SDF samples.
        output.SetFromVector(pressure_from_poses(self._layout, self._grid, self._X_OL(context), self._config)[0])

    def _calc(self, context, output):
        X_OL = torch.from_numpy(self._X_OL(context)).to(self._config.device)
        pressure, n_O = tactile_from_poses(self._layout, self._sdf, X_OL, self._config)
        output.set_value(TactileReading.from_taxels(self._layout, pressure[0].cpu().numpy(), n_O[0].cpu().numpy()))
