"""What a saved model was made from: the object ids it was trained on and selected on.

Every saved model records a `Provenance` in its config.json. Evaluation that reports on seen
objects must use held-out ones (`heldout_seen_ids`); the unseen split is for the final report
of shipped weights only (`evaluation_ids`), never for choosing weights.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from object_models.library import seeded_pick


@dataclass(frozen=True)
class Provenance:
    """``trained_on``: the objects whose data fitted the weights; ``selected_on``: the objects
    the run was validated or chosen on (a validation hold-out, a model-selection benchmark).
    ``reconstructed``: the lists were recovered after the fact (``note`` says how and what is unsure)."""

    trained_on: tuple[str, ...]
    selected_on: tuple[str, ...]
    reconstructed: bool = False
    note: str = ""

    def __post_init__(self):
        for name in ("trained_on", "selected_on"):
            ids = getattr(self, name)
            if len(set(ids)) != len(ids):
                raise ValueError(f"provenance: {name} lists an object more than once")
            object.__setattr__(self, name, tuple(sorted(ids)))

    @property
    def object_ids(self) -> set[str]:
        """Every object the weights have seen in training or selection."""
        return set(self.trained_on) | set(self.selected_on)


def heldout_seen_ids(library, provenances, count: int, seed: int) -> list[str]:
    """``count`` seen ids none of ``provenances`` trained or selected on, a seeded shuffle."""
    if any(p is None for p in provenances):
        raise ValueError("held-out seen objects: weights without provenance (which objects did they see?)")
    used = set().union(*(p.object_ids for p in provenances))
    heldout = [i for i in library.ids(split="seen") if i not in used]
    if count > len(heldout):
        raise ValueError(f"held-out seen objects: {count} asked, only {len(heldout)} seen objects are unused")
    return seeded_pick(heldout, count, seed)


def evaluation_ids(library, split: str, models, shipped, count: int, seed: int) -> list[str]:
    """The objects a benchmark reports on: ``split`` "heldout-seen" (`heldout_seen_ids` of the
    models' provenance), or "unseen", the final report, refused unless every model was loaded
    from one of the ``shipped`` weight directories."""
    if split == "heldout-seen":
        return heldout_seen_ids(library, [m.provenance for m in models], count, seed)
    if split != "unseen":
        raise ValueError(f"split '{split}': expected 'heldout-seen' or 'unseen'")
    shipped = {Path(d).resolve() for d in shipped}
    foreign = [str(m.weights_dir) for m in models if m.weights_dir is None or m.weights_dir.resolve() not in shipped]
    if foreign:
        raise ValueError(f"split 'unseen' is the final report of the shipped weights only, not of {foreign} "
                         "(choose weights on --split heldout-seen)")
    ids = library.ids(split="unseen")
    if count > len(ids):
        raise ValueError(f"--objects {count}: the unseen split has only {len(ids)} objects")
    return seeded_pick(ids, count, seed)


def check_held_out(ids, provenances, what: str) -> None:
    """ValueError naming the objects of ``ids`` that any of ``provenances`` trained or selected
    on (or a model without provenance): ``what`` (e.g. "the report holdout") must be clean."""
    if any(p is None for p in provenances):
        raise ValueError(f"{what}: weights without provenance (which objects did they see?)")
    used = set().union(*(p.object_ids for p in provenances))
    seen = sorted(set(ids) & used)
    if seen:
        raise ValueError(f"{what}: {len(seen)} objects the weights trained or were selected on, e.g. {seen[:3]}")
