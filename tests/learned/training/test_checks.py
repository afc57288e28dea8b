"""Every trainer's config checks its ranges when it is built, with the shared fields' rules written once."""

import dataclasses
import math

import pytest

from learned.training.checks import COMMON, check_config, held_out_split
from learned.training.diffusion import DiffusionTrainConfig
from learned.training.optim import OptimConfig
from learned.training.refiner import RefinerTrainConfig
from learned.training.tactile_encoder import TactileTrainConfig
from learned.training.where2grasp import TrainConfig

STEP_CONFIGS = (DiffusionTrainConfig, TactileTrainConfig, RefinerTrainConfig)
ALL_CONFIGS = (*STEP_CONFIGS, TrainConfig)


@pytest.mark.parametrize("cls", ALL_CONFIGS)
def test_the_defaults_pass(cls):
    check_config(cls())


SHARED_CASES = [
    ("steps", 0, "steps must be an integer >= 1, got 0"),
    ("steps", -5, "steps must be an integer >= 1, got -5"),
    ("steps_per_epoch", 0, "steps_per_epoch must be an integer >= 1"),
    ("batch_size", 0, "batch_size must be an integer >= 1, got 0"),
    ("val_fraction", 1.5, r"val_fraction must be a number in \[0, 1\), got 1.5"),
    ("val_fraction", 1.0, r"val_fraction must be a number in \[0, 1\), got 1.0"),
    ("val_fraction", -0.1, "val_fraction must be a number in"),
    ("val_fraction", math.nan, "val_fraction must be a number in .*, got nan"),
    ("corpus", (), "corpus must be a non-empty list"),
    ("corpus", ("",), "corpus entry 0 must be a non-empty string"),
    ("seed", -1, "seed must be an integer >= 0"),
    ("threads", -2, "threads must be an integer >= 0"),
]


@pytest.mark.parametrize("cls, name, value, problem", [
    (cls, *case) for cls in STEP_CONFIGS for case in SHARED_CASES
    if case[0] in {f.name for f in dataclasses.fields(cls)}])  # the diffusion trainer has no batch_size
def test_a_shared_field_out_of_range_is_refused_naming_the_config_and_field(cls, name, value, problem):
    with pytest.raises(ValueError, match=f"{cls.__name__}: {problem}"):
        cls(**{name: value})
    with pytest.raises(ValueError, match=problem):  # an override (the command line's --steps) is checked too
        dataclasses.replace(cls(), **{name: value})


@pytest.mark.parametrize("cls, name, value, problem", [
    (TrainConfig, "epochs", 0, "epochs must be an integer >= 1"),
    (TrainConfig, "batch_size", 0, "batch_size must be an integer >= 1"),
    (TrainConfig, "val_fraction", 1.5, "val_fraction must be a number in"),
    (TrainConfig, "pretrain_epochs", -1, "pretrain_epochs must be an integer >= 0"),
    (TrainConfig, "pretrain_lr", -1e-3, "pretrain_lr must be a number > 0"),
    (TrainConfig, "pretrain_lr", math.inf, "pretrain_lr must be a number > 0"),
    (TrainConfig, "encoder_lr_factor", 0.0, "encoder_lr_factor must be a number > 0"),
    (TrainConfig, "scales", [1.0, -1.0], "scales entry 1 must be a number > 0"),
    (TrainConfig, "partial_probability", 1.5, r"partial_probability must be a number in \[0, 1\]"),
    (TrainConfig, "threads", -1, "threads must be an integer >= 0"),
    (DiffusionTrainConfig, "objects_per_batch", 0, "objects_per_batch must be an integer >= 1"),
    (DiffusionTrainConfig, "grasps_per_object", 0, "grasps_per_object must be an integer >= 1"),
    (DiffusionTrainConfig, "scale_range", (1.2, 0.8), "scale_range must be .low, high. with low <= high"),
    (DiffusionTrainConfig, "tilt_max", -0.1, "tilt_max must be a number in"),
    (DiffusionTrainConfig, "where2grasp", "", "where2grasp must be a non-empty string"),
])
def test_a_trainers_own_field_out_of_range_is_refused(cls, name, value, problem):
    with pytest.raises(ValueError, match=f"{cls.__name__}: .*{problem}"):
        cls(**{name: value})


def test_every_problem_is_listed_at_once():
    with pytest.raises(ValueError, match="steps must .*; batch_size must .*; val_fraction must"):
        TactileTrainConfig(steps=0, batch_size=0, val_fraction=2.0)


def test_a_bad_learning_rate_is_refused_by_the_shared_optimiser_config():
    with pytest.raises(ValueError, match="optim.lr: must be a positive number"):
        dataclasses.replace(DiffusionTrainConfig(), optim=OptimConfig(lr=-1.0))


def test_the_shared_rules_are_the_ones_every_trainer_applies():
    for cls in ALL_CONFIGS:
        for name in set(COMMON) & {f.name for f in dataclasses.fields(cls)}:
            default = getattr(cls(), name)
            bad = "" if isinstance(default, str) else (() if isinstance(default, tuple) else -1)
            with pytest.raises(ValueError, match=f"{cls.__name__}: {name} must"):
                cls(**{name: bad})


def test_a_split_must_leave_objects_on_both_sides():
    val, fit = held_out_split(10, 0.2, seed=0, what="train x")
    assert len(val) == 2 and len(fit) == 8 and sorted([*val, *fit]) == list(range(10))
    assert len(held_out_split(3, 0.0, 0, "train x")[0]) == 0  # validation may be empty
    with pytest.raises(ValueError, match="train x: 1 usable object.*at least 2"):
        held_out_split(1, 0.1, 0, "train x")
    with pytest.raises(ValueError, match="train x: val_fraction 0.9 of 3 objects holds out 3, leaving none"):
        held_out_split(3, 0.9, 0, "train x")
