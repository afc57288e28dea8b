"""Scores of a binary classifier (a success probe, a critic) against simulator labels."""

from __future__ import annotations

import numpy as np
from scipy.stats import rankdata


def roc_auc(scores, labels) -> float:
    """The area under the ROC curve: Pr(score of a positive > score of a negative), ties
    counting one half (the Mann-Whitney statistic). NaN when one class is absent."""
    scores, labels = np.asarray(scores, float), np.asarray(labels, bool)
    if scores.shape != labels.shape or scores.ndim != 1:
        raise ValueError(f"roc_auc: scores {scores.shape} and labels {labels.shape} must be matching 1-D arrays")
    positives, negatives = int(labels.sum()), int((~labels).sum())
    if not positives or not negatives:
        return float("nan")
    ranks = rankdata(scores)
    return float((ranks[labels].sum() - positives * (positives + 1) / 2) / (positives * negatives))
