"""The Where2Grasp palm-anchor field as a LeafSystem: a point cloud in, per-point scores out."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.perception import PointCloud
from pydrake.systems.framework import LeafSystem

from diagrams.systems.point_cloud import cloud_arrays
from learned.where2grasp.model import Where2Grasp


class AnchorField(LeafSystem):
    """Per-point palm-anchor scores s_i in [0, 1] of an object point cloud (Where2Grasp).

    .. pydrake_system::

        name: AnchorField
        input_ports:
        - object.cloud
        output_ports:
        - object.anchor_scores

    ``object.cloud`` is a Drake ``PointCloud`` of the object in its frame O (xyzs p_OQ in m and
    outward normals; the normals are not used here). ``object.anchor_scores`` is an abstract
    (N,) numpy array. The output depends on the cloud only, so the model runs once per cloud.
    ``model`` defaults to the shipped weights (`Where2Grasp.from_pretrained()`). A bad cloud
    (empty, NaN, no normals) raises ValueError naming the port when the output is evaluated.
    """

    def __init__(self, model: Where2Grasp | None = None):
        super().__init__()
        self._model = (model if model is not None else Where2Grasp.from_pretrained()).eval()
        self.DeclareAbstractInputPort("object.cloud", AbstractValue.Make(PointCloud()))
        self.DeclareAbstractOutputPort("object.anchor_scores", lambda: AbstractValue.Make(np.zeros(0)),
                                       self._calc, {self.all_input_ports_ticket()})

    def scores(self, points_O) -> np.ndarray:
        """s (N,) of a cloud (N, 3) in O; ValueError naming the problem of a bad cloud."""
        points_O = np.asarray(points_O, dtype=float)
        if points_O.ndim != 2 or points_O.shape[1] != 3:
            raise ValueError(f"AnchorField object.cloud: expected points of shape (N, 3), got {points_O.shape}")
        try:
            return self._model.predict(points_O)
        except ValueError as e:
            raise ValueError(f"AnchorField object.cloud: {e}") from None

    def _calc(self, context, output):
        points_O, _ = cloud_arrays(self.get_input_port().Eval(context), "AnchorField object.cloud")
        output.set_value(self.scores(points_O))
