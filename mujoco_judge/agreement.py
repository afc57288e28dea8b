"""How two judges agree on the same grasps: the 2x2 confusion matrix and Cohen's kappa."""

from __future__ import annotations

import numpy as np


def confusion(first: list[bool], second: list[bool]) -> np.ndarray:
    """Counts (2, 2): rows the first judge (held, failed), columns the second (held, failed)."""
    if len(first) != len(second):
        raise ValueError(f"confusion: {len(first)} verdicts of the first judge, {len(second)} of the second")
    matrix = np.zeros((2, 2), dtype=int)
    for a, b in zip(first, second):
        matrix[0 if a else 1, 0 if b else 1] += 1
    return matrix


def cohen_kappa(matrix: np.ndarray) -> float | None:
    """Cohen's kappa of a confusion matrix: (observed - chance agreement) / (1 - chance); None
    when chance agreement is 1 (both judges gave one verdict to every grasp) or there are no grasps."""
    matrix = np.asarray(matrix, dtype=float)
    total = matrix.sum()
    if total == 0:
        return None
    observed = np.trace(matrix) / total
    chance = float(matrix.sum(axis=1) @ matrix.sum(axis=0)) / total ** 2
    return None if chance >= 1.0 else float((observed - chance) / (1.0 - chance))


def format_confusion(matrix: np.ndarray, first: str = "Drake", second: str = "MuJoCo") -> str:
    """The matrix as two printed lines."""
    return (f"{first} held: {second} held {matrix[0, 0]}, failed {matrix[0, 1]}; "
            f"{first} failed: {second} held {matrix[1, 0]}, failed {matrix[1, 1]}")
