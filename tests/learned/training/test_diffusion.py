import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from hand_models import HandSpec
from learned.datasets.grasp_dataset import shard_paths
from learned.datasets.grasp_shards import read_shard, shard_name, write_shard
from learned.diffusion.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig
from learned.training.diffusion import (
    DiffusionTrainConfig,
    TrainingObject,
    augmentation,
    draw_weights,
    make_batch,
    train,
    training_objects,
)
from learned.training.optim import OptimConfig
from object_models import ObjectLibrary
from object_models.holdout import seen_holdout

SAMPLE = Path(__file__).parents[2] / "data" / "grasp_sample" / "heuristic"


def tiny(anchored=True, **overrides) -> DiffusionTrainConfig:
    small = GraspDiffusionConfig(anchored=anchored, num_points=256)
    settings = dict(corpus=(str(SAMPLE),), model=small, steps=4, steps_per_epoch=2, objects_per_batch=2,
                    grasps_per_object=2, val_fraction=0.0, optim=OptimConfig(warmup_steps=1))
    return DiffusionTrainConfig(**{**settings, **overrides})


@pytest.mark.parametrize("anchored", [True, False])
def test_training_lowers_the_loss_and_resumes_exactly(tmp_path, assert_resumes_exactly, anchored):
    config = tiny(anchored, steps=8, optim=OptimConfig(lr=3e-3, warmup_steps=1))
    complete = train(config, tmp_path / "complete")
    history = [json.loads(line) for line in (tmp_path / "complete" / "history.jsonl").read_text().splitlines()]
    assert history[-1]["loss"] < history[0]["loss"]
    assert_resumes_exactly(train, config, tmp_path / "complete")
    model = GraspDiffusion.from_pretrained(complete)
    assert model.config.anchored == anchored and len(model.config.joint_lower) == 20


def test_a_different_config_is_refused(tmp_path):
    train(tiny(), tmp_path)
    with pytest.raises(ValueError, match="different config"):
        train(dataclasses.replace(tiny(), optim=OptimConfig(lr=5e-4, warmup_steps=1)), tmp_path)


@pytest.mark.parametrize("foreign", ["unseen", "report", "selection"])
def test_unseen_and_holdout_objects_never_enter_training(tmp_path, foreign):
    object_id = ObjectLibrary.default().ids(split="unseen")[0] if foreign == "unseen" else seen_holdout(foreign)[0]
    shard = read_shard(shard_paths(SAMPLE)[0])
    shard.attrs.update(object_id=object_id, split="seen")  # a mislabelled shard must not slip through
    corpus = tmp_path / "corpus"
    write_shard(corpus / "shards" / shard_name(object_id), shard)
    with pytest.raises(ValueError, match="outside the training pool"):
        train(dataclasses.replace(tiny(), corpus=(str(corpus),)), tmp_path / "out")
    assert not (tmp_path / "out").exists()  # read before the run directory is claimed


def test_missing_weights_or_too_few_objects_are_refused_before_the_run_directory(tmp_path):
    with pytest.raises(FileNotFoundError):
        train(tiny(where2grasp=str(tmp_path / "no_weights")), tmp_path / "out")
    with pytest.raises(ValueError, match=r"objects with successful grasps in .*: val_fraction 0.9 of 3 objects"):
        train(tiny(val_fraction=0.9), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def _object(source, category, index):
    return TrainingObject(f"{source}/{category}_{index}", source, category, np.zeros((0, 29)), None)


def test_balanced_draws_give_each_source_then_each_category_an_equal_share():
    objects = ([_object("random_urdfs", "cluster_00", i) for i in range(30)]
               + [_object("random_urdfs", "cluster_01", i) for i in range(10)]
               + [_object("procedural", "mug", i) for i in range(4)])
    weights = draw_weights(objects, balance=True)
    assert weights[:30].sum() == pytest.approx(0.25) and weights[30:40].sum() == pytest.approx(0.25)
    assert weights[40:].sum() == pytest.approx(0.5) and np.allclose(weights[40:], 0.125)
    assert np.allclose(draw_weights(objects, balance=False), 1 / 44)


def test_augmentation_tilts_within_its_bound_and_scales_within_its_range():
    config = DiffusionTrainConfig(tilt_max=0.26, scale_range=(0.85, 1.15))
    rng = np.random.default_rng(0)
    draws = [augmentation(config, rng) for _ in range(500)]
    for R, _ in draws:
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    tilts = np.array([np.arccos(np.clip(R[2, 2], -1, 1)) for R, _ in draws])
    scales = np.array([s for _, s in draws])
    assert tilts.max() <= 0.26 + 1e-9 and tilts.max() > 0.2
    assert 0.85 <= scales.min() < 0.9 and 1.1 < scales.max() <= 1.15
    upright = DiffusionTrainConfig(tilt_max=0.0, scale_range=(1.0, 1.0))
    R, s = augmentation(upright, rng)
    assert R[2, 2] == pytest.approx(1.0) and s == 1.0


def test_a_batch_scales_the_cloud_and_the_palm_but_not_the_joints():
    hand = HandSpec.load()
    fc = dataclasses.replace(tiny(), corpus=(str(SAMPLE.with_name("force-closure")),))  # joints differ per grasp
    objects = training_objects(fc, hand)
    config = dataclasses.replace(fc, tilt_max=0.0, rotate_about_z=False, scale_range=(1.1, 1.1), palm_jitter=0.0,
                                 objects_per_batch=1)
    batch = make_batch(objects[:1], config, np.random.default_rng(0), "cpu")
    o = objects[0]
    picked = [np.flatnonzero(np.all(np.isclose(o.q[:, 9:], row[9:].numpy(), atol=1e-6), axis=1))
              for row in batch["q"]]
    assert all(len(p) for p in picked)  # joints unchanged
    for row, p in zip(batch["q"].numpy(), picked):
        assert np.allclose(row[:3], 1.1 * o.q[p[0], :3], atol=1e-6)
    assert np.abs(batch["points"].numpy()).max() == pytest.approx(1.1 * np.abs(o.whole.points_K).max(), rel=0.05)


def test_a_view_draw_is_a_seen_cloud_in_k_with_its_grasps_moved_into_k(view_corpus):
    hand = HandSpec.load()
    config = dataclasses.replace(tiny(), corpus=(str(SAMPLE.with_name("force-closure")),), view_corpus=str(view_corpus),
                                 view_fraction=1.0, tilt_max=0.0, rotate_about_z=False, scale_range=(1.0, 1.0),
                                 palm_jitter=0.0, objects_per_batch=1, seen_radius=0.01)
    objects = [o for o in training_objects(config, hand) if o.views[0]]
    assert objects, "no sample object's view saw a grasp's anchor"
    for seed in range(4):
        o = objects[seed % len(objects)]
        batch = make_batch([o], config, np.random.default_rng(seed), "cpu")
        clouds = [c for group in o.views for c in group]
        points = batch["points"].numpy()[0].astype(float)
        cloud = next(c for c in clouds
                     if np.linalg.norm(points[:, None] - c.points_K[None], axis=-1).min(axis=1).max() < 1e-6)
        seen_rows = [np.flatnonzero(np.all(np.isclose(o.q[:, 3:], row[3:].numpy(), atol=1e-6), axis=1))
                     for row in batch["q"]]
        for row, rows in zip(batch["q"].numpy(), seen_rows):
            assert set(rows) & set(cloud.rows)
            np.testing.assert_allclose(row[:3], o.q[rows[0], :3] - cloud.p_OK, atol=1e-6)
        assert np.linalg.norm(batch["anchor_p"].numpy() - batch["palm_O"].numpy(), axis=1).max() < 0.2


def test_a_fine_tune_starts_from_its_weights_and_keeps_their_provenance(tmp_path, view_corpus):
    from learned.pretrained import WEIGHTS_FILE
    from learned.tensor_files import file_sha256
    start = train(tiny(steps=2), tmp_path / "start")
    # a learning rate of 1e-9 in its first steps: the weights stay where they started
    frozen = tiny(steps=2, optim=OptimConfig(warmup_steps=10**6, weight_decay=0.0), init_from=str(start),
                  view_corpus=str(view_corpus))
    tuned = GraspDiffusion.from_pretrained(train(frozen, tmp_path / "tuned"))
    first = GraspDiffusion.from_pretrained(start)
    fresh = GraspDiffusion.from_pretrained(train(dataclasses.replace(frozen, init_from=None), tmp_path / "fresh"))
    gaps = {name: [(value - model.state_dict()[name]).abs().max().item() for model in (tuned, fresh)]
            for name, value in first.state_dict().items() if value.is_floating_point()}
    assert max(tuned_gap for tuned_gap, _ in gaps.values()) < 1e-6
    assert max(fresh_gap for _, fresh_gap in gaps.values()) > 1e-4  # two steps at 1e-3 moved the start
    assert set(first.provenance.trained_on) <= set(tuned.provenance.trained_on)
    assert tuned.provenance.note == f"fine-tuned from weights sha256 {file_sha256(start / WEIGHTS_FILE)}"
    other = dataclasses.replace(frozen, model=GraspDiffusionConfig(num_points=128))
    with pytest.raises(ValueError, match="init_from .* other settings .*differs in: .*num_points"):
        train(other, tmp_path / "other")
