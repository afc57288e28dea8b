"""Held-out seen objects avoid every object a model saw; the unseen split is for shipped weights only."""

from types import SimpleNamespace

import pytest

from learned.provenance import Provenance, evaluation_ids, heldout_seen_ids
from object_models import ObjectLibrary


def test_heldout_seen_ids_avoid_the_provenance_and_are_seeded():
    library = ObjectLibrary.default()
    seen = library.ids(split="seen")
    a, b = Provenance(tuple(seen[:300]), tuple(seen[300:340])), Provenance(tuple(seen[500:]), ())
    ids = heldout_seen_ids(library, [a, b], 20, seed=3)
    assert len(set(ids)) == 20 and set(ids) <= set(seen[340:500])
    assert ids == heldout_seen_ids(library, [a, b], 20, seed=3) != heldout_seen_ids(library, [a, b], 20, seed=4)
    with pytest.raises(ValueError, match="161 asked, only 160 seen objects are unused"):
        heldout_seen_ids(library, [a, b], 161, seed=0)
    with pytest.raises(ValueError, match="without provenance"):
        heldout_seen_ids(library, [a, None], 1, seed=0)


def test_unseen_split_only_for_shipped_weights(tmp_path):
    library = ObjectLibrary.default()
    shipped = tmp_path / "shipped"
    model = SimpleNamespace(provenance=Provenance(("procedural/can_01",), ()), weights_dir=shipped)
    ids = evaluation_ids(library, "unseen", [model], [shipped], 5, seed=0)
    assert len(ids) == 5 and all(library.info(i).split == "unseen" for i in ids)
    retrained = SimpleNamespace(provenance=model.provenance, weights_dir=tmp_path / "mine")
    with pytest.raises(ValueError, match="final report of the shipped weights only"):
        evaluation_ids(library, "unseen", [retrained], [shipped], 5, seed=0)
    assert all(library.info(i).split == "seen" for i in evaluation_ids(library, "heldout-seen", [retrained], [], 5, 0))
