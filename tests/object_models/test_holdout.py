from collections import Counter

import pytest

from learned.provenance import check_held_out
from learned.shipped import shipped_holdout, shipped_provenances
from object_models import ObjectLibrary
from object_models.holdout import make_seen_holdout, seen_holdout, training_pool


@pytest.fixture(scope="module")
def library():
    return ObjectLibrary.default()


def test_the_holdout_sets_are_seen_disjoint_and_outside_the_training_pool(library):
    report, selection = set(seen_holdout("report")), set(seen_holdout("selection"))
    pool = set(training_pool(library))
    assert len(report) == 100 and len(selection) == 39 and not report & selection
    assert all(library.info(i).split == "seen" for i in report | selection)
    assert pool | report | selection == set(library.ids("seen")) and not pool & (report | selection)
    assert Counter(library.info(i).source for i in report) == {"random_urdfs": 76, "procedural": 16, "ycb": 8}


def test_the_shipped_weights_never_saw_the_report_holdout_nor_trained_on_the_selection_one(library):
    assert shipped_holdout("report", 100) == seen_holdout("report")
    assert shipped_holdout("selection", 39) == seen_holdout("selection")
    with pytest.raises(ValueError, match="the report holdout has 100 objects"):
        shipped_holdout("report", 101)
    provenances = shipped_provenances()
    with pytest.raises(ValueError, match="trained or were selected on"):
        check_held_out(provenances[0].trained_on[:2], provenances[:1], "a training set")


def test_training_pool_by_source_and_bad_names(library):
    household = training_pool(library, ("procedural", "ycb"))
    assert {library.info(i).source for i in household} == {"procedural", "ycb"}
    assert len(household) + len(training_pool(library, ("random_urdfs",))) == len(training_pool(library))
    with pytest.raises(ValueError, match="sources \\['shapenet'\\]"):
        training_pool(library, ("shapenet",))
    with pytest.raises(ValueError, match="seen holdout 'test'"):
        seen_holdout("test")


def test_make_seen_holdout_takes_each_sources_share_outside_the_excluded(library):
    exclude = set(library.ids("seen")[::2])
    sets = make_seen_holdout(library, exclude, {"a": 20, "b": 10}, seed=3)
    assert not (set(sets["a"]) | set(sets["b"])) & exclude and not set(sets["a"]) & set(sets["b"])
    assert Counter(library.info(i).source for i in sets["a"]) == {"random_urdfs": 15, "procedural": 3, "ycb": 2}
    assert sets == make_seen_holdout(library, exclude, {"a": 20, "b": 10}, seed=3)
    with pytest.raises(ValueError, match="free"):
        make_seen_holdout(library, exclude, {"a": 500}, seed=3)
