import json
from collections import Counter
from pathlib import Path

import pytest

from learned.datasets.grasp_dataset import GraspDataset
from learned.training.where2grasp import TrainConfig, pick_objects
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


@pytest.fixture(scope="module")
def split_file():
    """The frozen split file as written, read without the library."""
    return json.loads(split_module.SPLIT_FILE.read_text())


def test_the_split_file_puts_every_category_in_one_split(split_file):
    objects = split_file["objects"]
    splits_of = {}
    for o in objects:
        splits_of.setdefault(o["category"], set()).add(o["split"])
    assert set().union(*splits_of.values()) == {"seen", "unseen"}
    assert sorted(c for c, s in splits_of.items() if len(s) > 1) == []
    unseen = {c for c, s in splits_of.items() if s == {"unseen"}}
    assert unseen == set(split_file["unseen_categories"])
    assert {o["source"] for o in objects if o["split"] == "unseen"} == {"procedural", "random_urdfs", "ycb"}
    assert dict(Counter(f"{o['source']}/{o['split']}" for o in objects)) == split_file["counts"]
    ids = {o["id"] for o in objects}
    assert len(ids) == len(objects) and not ids & set(split_file["excluded"])


def test_no_training_list_holds_an_unseen_category(lib, split_file):
    category = {o["id"]: o["category"] for o in split_file["objects"]}
    unseen_categories = set(split_file["unseen_categories"])
    training = lib.training_ids()
    assert set(training) == {o["id"] for o in split_file["objects"] if o["split"] == "seen"}
    assert not {category[i] for i in training} & unseen_categories
    for o in split_file["objects"]:  # the library reports the file's category and split
        info = lib.info(o["id"])
        assert (info.category, info.split) == (o["category"], o["split"])
    # The lists the trainers and the committed training sample use.
    picked = pick_objects(lib, TrainConfig(max_objects=len(training)))
    assert len(picked) == len(training) and not {category[i] for i in picked} & unseen_categories
    unseen_id = lib.ids("unseen")[0]
    with pytest.raises(ValueError, match="not training ids"):
        pick_objects(lib, TrainConfig(object_ids=[training[0], unseen_id]))
    sample = GraspDataset(sorted((Path(__file__).parents[1] / "data" / "grasp_sample").iterdir()))
    assert sample.object_ids and not {category[i] for i in sample.object_ids} & unseen_categories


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
