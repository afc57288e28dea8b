import json
from collections import Counter

import pytest

from object_models import DEFAULT_OBJECT_ID, ObjectError, ObjectLibrary
from object_models import split as split_module


@pytest.fixture(scope="module")
def lib():
    return ObjectLibrary.default()


def test_totals_match_the_split_sizes(lib):
    assert abs(len(lib.ids()) - 1000) <= 20
    assert abs(len(lib.ids("seen")) - 800) <= 20
    assert abs(len(lib.ids("unseen")) - 200) <= 10
    assert lib.ids() == sorted(lib.ids())
    assert Counter(lib.info(i).source for i in lib.ids()).keys() == {"procedural", "random_urdfs", "ycb"}


def test_no_unseen_category_in_training_and_no_category_in_both_splits(lib):
    unseen_categories = {lib.info(i).category for i in lib.ids("unseen")}
    training = lib.training_ids()
    assert training == lib.ids("seen")
    assert not {lib.info(i).category for i in training} & unseen_categories
    assert {lib.info(i).source for i in lib.ids("unseen")} == {"procedural", "random_urdfs", "ycb"}


def test_default_object_is_a_seen_can(lib):
    info = lib.info(DEFAULT_OBJECT_ID)
    assert (info.source, info.category, info.split) == ("procedural", "can", "seen")


def test_unknown_id_is_an_error_naming_it_with_suggestions(lib):
    with pytest.raises(ObjectError, match=r"unknown object 'procedural/can_0'.*did you mean 'procedural/can_0\d'"):
        lib.info("procedural/can_0")
    with pytest.raises(ObjectError, match="unknown object 'nowhere/at_all'"):
        lib.load("nowhere/at_all")


def test_nan_random_urdf_is_excluded_with_its_reason(lib):
    with pytest.raises(ObjectError, match=r"'random_urdfs/168' is excluded.*NaN"):
        lib.info("random_urdfs/168")


def test_split_file_is_what_the_documented_command_writes():
    on_disk = json.loads(split_module.SPLIT_FILE.read_text())
    assert on_disk == json.loads(split_module.dumps(split_module.generate()))
