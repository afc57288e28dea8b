"""The Where2Grasp palm-anchor field as a LeafSystem: a point cloud in, per-point scores out."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from learned.where2grasp import Where2Grasp


class AnchorField(LeafSystem):
    """Per-point palm-anchor scores s_i in [0, 1] of an object point cloud (Where2Grasp).

    .. pydrake_system::

        name: AnchorField
        input_ports:
        - object.points
        output_ports:
        - object.anchor_scores

    ``object.points`` is the cloud p_OQ in the object frame O, metres: an abstract (N, 3)
    numpy array, or with ``num_points`` given a vector port of size 3 N (x0, y0, z0, x1, ...).
    ``object.anchor_scores`` is (N,), abstract or, with ``num_points``, a vector port of size N.
    ``model`` defaults to the shipped weights (`Where2Grasp.from_pretrained()`). A bad cloud
    (empty, NaN, wrong shape) raises ValueError when the output is evaluated.
    """

    def __init__(self, model: Where2Grasp | None = None, num_points: int | None = None):
        super().__init__()
        self._model = (model if model is not None else Where2Grasp.from_pretrained()).eval()
        self._num_points = num_points
        if num_points is None:
            self.DeclareAbstractInputPort("object.points", AbstractValue.Make(np.zeros((0, 3))))
            self.DeclareAbstractOutputPort("object.anchor_scores", lambda: AbstractValue.Make(np.zeros(0)),
                                           self._calc_abstract)
        else:
            self.DeclareVectorInputPort("object.points", 3 * num_points)
            self.DeclareVectorOutputPort("object.anchor_scores", num_points, self._calc_vector)

    def scores(self, points_O) -> np.ndarray:
        """s (N,) of a cloud (N, 3) in O; ValueError naming the problem of a bad cloud."""
        points_O = np.asarray(points_O, dtype=float)
        if points_O.ndim != 2 or points_O.shape[1] != 3:
            raise ValueError(f"AnchorField object.points: expected shape (N, 3), got {points_O.shape}")
        try:
            return self._model.predict(points_O)
        except ValueError as e:
            raise ValueError(f"AnchorField object.points: {e}") from None

    def _calc_abstract(self, context, output):
        output.set_value(self.scores(self.get_input_port(0).Eval(context)))

    def _calc_vector(self, context, output):
        output.SetFromVector(self.scores(self.get_input_port(0).Eval(context).reshape(-1, 3)))
