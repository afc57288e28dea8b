"""The Where2Grasp trainer's run-wide checks come before its run directory is claimed."""

import pytest

from learned.training.where2grasp import TrainConfig, train
from object_models import ObjectLibrary


@pytest.mark.parametrize("count, val_fraction, problem", [
    (1, 0.1, "train where2grasp: 1 usable object.*at least 2 are needed"),
    (3, 0.9, "train where2grasp: val_fraction 0.9 of 3 objects holds out 3, leaving none to train on"),
])
def test_objects_that_cannot_be_split_are_refused_before_the_run_directory(tmp_path, count, val_fraction, problem):
    library = ObjectLibrary.default()
    config = TrainConfig(object_ids=library.training_ids()[:count], val_fraction=val_fraction)
    with pytest.raises(ValueError, match=problem):
        train(config, tmp_path / "run", library)
    assert not (tmp_path / "run").exists()
