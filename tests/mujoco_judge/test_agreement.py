import numpy as np
import pytest

from mujoco_judge.agreement import cohen_kappa, confusion


def test_the_confusion_matrix_counts_drake_rows_and_mujoco_columns():
    matrix = confusion([True, True, False, False, True], [True, False, False, True, True])
    assert matrix.tolist() == [[2, 1], [1, 1]]


def test_kappa_is_one_for_agreement_zero_for_chance_and_none_without_variety():
    assert cohen_kappa(np.array([[5, 0], [0, 3]])) == 1.0
    assert cohen_kappa(np.array([[1, 1], [1, 1]])) == 0.0
    # observed 0.8, chance 0.5 * 0.5 + 0.5 * 0.5 = 0.5
    assert cohen_kappa(np.array([[4, 1], [1, 4]])) == pytest.approx(0.6)
    assert cohen_kappa(np.array([[4, 0], [0, 0]])) is None


def test_verdicts_of_unequal_length_are_refused():
    with pytest.raises(ValueError, match="3 verdicts of the first judge, 2 of the second"):
        confusion([True, False, True], [True, False])
