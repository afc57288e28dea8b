import dataclasses
import json
import shutil
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from learned.grasp_dataset import shard_paths
from learned.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig
from learned.grasp_shards import read_shard, shard_name, write_shard
from learned.train_diffusion import DiffusionTrainConfig, train
from object_models import ObjectLibrary

SAMPLE = Path(__file__).parents[1] / "data" / "grasp_sample" / "heuristic"


def tiny(anchored=True, **overrides) -> DiffusionTrainConfig:
    small = GraspDiffusionConfig(anchored=anchored, num_points=256)
    settings = dict(corpus=(str(SAMPLE),), model=small, steps=4, steps_per_epoch=2, objects_per_batch=2,
                    grasps_per_object=2, val_fraction=0.0, warmup_steps=1)
    return DiffusionTrainConfig(**{**settings, **overrides})


@pytest.mark.parametrize("anchored", [True, False])
def test_training_lowers_the_loss_and_resumes_exactly(tmp_path, anchored):
    config = tiny(anchored, steps=8, lr=3e-3)
    complete = train(config, tmp_path / "complete")
    history = [json.loads(line) for line in (tmp_path / "complete" / "history.jsonl").read_text().splitlines()]
    assert history[-1]["loss"] < history[0]["loss"]
    # Interrupted after the checkpoint at step 4: the resumed run ends with the same weights.
    resumed = tmp_path / "resumed"
    shutil.copytree(tmp_path / "complete", resumed)
    for name in ("checkpoint_0006", "checkpoint_0008", "model", "history.jsonl"):
        shutil.rmtree(resumed / name) if (resumed / name).is_dir() else (resumed / name).unlink()
    train(config, resumed)
    a, b = load_file(str(complete / "model.safetensors")), load_file(str(resumed / "model" / "model.safetensors"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    model = GraspDiffusion.from_pretrained(complete)
    assert model.config.anchored == anchored and len(model.config.joint_lower) == 20


def test_a_different_config_is_refused(tmp_path):
    train(tiny(), tmp_path)
    with pytest.raises(ValueError, match="different config"):
        train(dataclasses.replace(tiny(), lr=5e-4), tmp_path)


def test_unseen_objects_never_enter_training(tmp_path):
    unseen = ObjectLibrary.default().ids(split="unseen")[0]
    shard = read_shard(shard_paths(SAMPLE)[0])
    shard.attrs.update(object_id=unseen, split="seen")  # a mislabelled shard must not slip through
    corpus = tmp_path / "corpus"
    write_shard(corpus / "shards" / shard_name(unseen), shard)
    with pytest.raises(ValueError, match="outside the training split"):
        train(dataclasses.replace(tiny(), corpus=(str(corpus),)), tmp_path / "out")
