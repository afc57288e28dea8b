"""The range checks of the trainers' configs, written once.

Every trainer's config calls `check_config(self, own_rules)` in its ``__post_init__``: the
rules of `COMMON` apply to the fields it shares with the other trainers (``steps``,
``batch_size``, ``val_fraction``, ``corpus``, ...), ``own_rules`` to its own. A config that
breaks one cannot be built, so a bad value (from ``--config``, an option or ``dataclasses.replace``)
is one ValueError naming the field before anything is claimed or written. A rule is a function of
the value giving its problem (None: fine), made by `whole`, `number`, `optional` and `each`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

Rule = Callable[[object], "str | None"]


def whole(minimum: int) -> Rule:
    """An integer >= ``minimum``."""
    def rule(value):
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= minimum
        return None if ok else f"must be an integer >= {minimum}"
    return rule


def number(low: float = -math.inf, high: float = math.inf, above: bool = False, below: bool = False) -> Rule:
    """A finite number in [low, high] (``above``: > low; ``below``: < high)."""
    lower, upper = f"{'(' if above else '['}{low:g}", f"{high:g}{')' if below else ']'}"
    wanted = (f"a number > {low:g}" if above else f"a number >= {low:g}") if high == math.inf else \
        f"a number in {lower}, {upper}"

    def rule(value):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            return f"must be {wanted}"
        inside = (value > low if above else value >= low) and (value < high if below else value <= high)
        return None if inside else f"must be {wanted}"
    return rule


def optional(rule: Rule) -> Rule:
    """None, or a value that ``rule`` accepts."""
    return lambda value: None if value is None else rule(value)


def each(rule: Rule) -> Rule:
    """A non-empty list or tuple whose every entry ``rule`` accepts."""
    def check(value):
        if not isinstance(value, (list, tuple)) or not value:
            return "must be a non-empty list"
        problems = [f"entry {i} {p}" for i, v in enumerate(value) if (p := rule(v)) is not None]
        return problems[0] if problems else None
    return check


def text(value) -> str | None:
    """A non-empty string."""
    return None if isinstance(value, str) and value.strip() else "must be a non-empty string"


# The rules of the fields that more than one trainer's config has.
COMMON: dict[str, Rule] = {
    "steps": whole(1),
    "steps_per_epoch": whole(1),
    "epochs": whole(1),
    "batch_size": whole(1),
    "val_fraction": number(0.0, 1.0, below=True),
    "seed": whole(0),
    "threads": optional(whole(0)),
    "corpus": each(text),
}


def check_config(config, own: dict[str, Rule] | None = None) -> None:
    """ValueError listing every field of ``config`` that breaks its rule (`COMMON`'s, then ``own``)."""
    rules = {**{name: rule for name, rule in COMMON.items() if hasattr(config, name)}, **(own or {})}
    problems = [f"{name} {problem}, got {getattr(config, name)!r}" for name, rule in rules.items()
                if (problem := rule(getattr(config, name))) is not None]
    if problems:
        raise ValueError(f"{type(config).__name__}: " + "; ".join(problems))


def held_out_split(count: int, val_fraction: float, seed: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(held-out indices, training indices) of ``count`` objects: the first
    ``round(val_fraction * count)`` of a permutation seeded with ``seed + 1``; ValueError naming
    ``what`` when there are fewer than two objects or none would be left to train on."""
    if count < 2:
        raise ValueError(f"{what}: {count} usable object(s); at least 2 are needed")
    n_val = int(round(val_fraction * count))
    if n_val >= count:
        raise ValueError(f"{what}: val_fraction {val_fraction} of {count} objects holds out {n_val}, leaving none "
                         f"to train on")
    order = np.random.default_rng(seed + 1).permutation(count)
    return order[:n_val], order[n_val:]
