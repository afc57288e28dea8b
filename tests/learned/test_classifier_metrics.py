import math

import numpy as np
import pytest

from learned.classifier_metrics import expected_calibration_error, reliability, roc_auc


def test_auc_by_hand():
    labels = [True, True, False, False]
    assert roc_auc([0.9, 0.8, 0.3, 0.1], labels) == 1.0
    assert roc_auc([0.1, 0.3, 0.8, 0.9], labels) == 0.0
    # positives 0.9, 0.2; negatives 0.5, 0.2: pairs (0.9>0.5) (0.9>0.2) (0.2<0.5) (0.2=0.2) -> (1 + 1 + 0 + 0.5) / 4
    assert roc_auc([0.9, 0.2, 0.5, 0.2], labels) == pytest.approx(0.625)
    assert math.isnan(roc_auc([0.1, 0.2], [True, True]))


def test_auc_of_random_scores_is_near_one_half():
    rng = np.random.default_rng(0)
    assert roc_auc(rng.random(20000), rng.random(20000) < 0.3) == pytest.approx(0.5, abs=0.02)
    with pytest.raises(ValueError, match="matching 1-D arrays"):
        roc_auc([0.1, 0.2], [True])


def test_calibration_by_hand():
    # Bin [0.2, 0.3): predicted 0.2 twice, one positive -> |0.2 - 0.5|; bin [0.9, 1]: predicted 0.9 twice, both -> 0.1.
    p, y = [0.2, 0.2, 0.9, 0.9], [True, False, True, True]
    assert reliability(p, y) == [(0.2, 0.5, 2), (0.9, 1.0, 2)]
    assert expected_calibration_error(p, y) == pytest.approx(0.5 * 0.3 + 0.5 * 0.1)
    rng = np.random.default_rng(0)
    q = rng.random(50000)
    assert expected_calibration_error(q, rng.random(50000) < q) < 0.01  # calibrated by construction
    with pytest.raises(ValueError, match=r"must lie in \[0, 1\]"):
        reliability([1.5], [True])
