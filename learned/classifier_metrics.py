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


def reliability(probabilities, labels, bins: int = 10) -> list[tuple[float, float, int]]:
    """Per equal-width bin of predicted probability (empty bins left out): (mean predicted,
    observed frequency of positives, count)."""
    p, y = np.asarray(probabilities, float), np.asarray(labels, bool)
    if p.shape != y.shape or p.ndim != 1:
        raise ValueError(f"reliability: probabilities {p.shape} and labels {y.shape} must be matching 1-D arrays")
    if np.any((p < 0) | (p > 1)) or not np.all(np.isfinite(p)):
        raise ValueError("reliability: probabilities must lie in [0, 1]")
    index = np.minimum((p * bins).astype(int), bins - 1)
    return [(float(p[index == b].mean()), float(y[index == b].mean()), int((index == b).sum()))
            for b in range(bins) if np.any(index == b)]


def expected_calibration_error(probabilities, labels, bins: int = 10) -> float:
    """Sum over `reliability` bins of (count / n) |mean predicted - observed frequency|."""
    table = reliability(probabilities, labels, bins)
    total = sum(count for _, _, count in table)
    return float(sum(count / total * abs(predicted - observed) for predicted, observed, count in table))
