"""Training the view completion: a small run on the sample objects' views trains, keeps its
provenance, resumes exactly, and a bad config is refused before anything is written."""

import dataclasses

import numpy as np
import pytest

from learned.completion.model import ViewCompletion, ViewCompletionConfig
from learned.datasets.view_shards import read_view_corpus
from learned.points.free_space import behind_view
from learned.points.pointnet2 import PointNet2Config
from learned.training.completion import CompletionTrainConfig, draw, object_targets, train
from object_models import ObjectLibrary


def tiny(view_corpus) -> CompletionTrainConfig:
    encoder = PointNet2Config(extra_channels=3, centroids=(32, 8), radii=(0.03, 0.06), neighbours=(8, 8),
                              sa_mlps=((16,), (16,)), global_mlp=(16,), feature_dim=16)
    return CompletionTrainConfig(corpus=(str(view_corpus),), model=ViewCompletionConfig(encoder, hidden=(16,)),
                                 points=128, query_pool=256, queries_per_cloud=32, steps=8, steps_per_epoch=2,
                                 batch_size=2, val_fraction=0.3)


def test_a_draw_is_a_view_in_k_turned_about_z_with_the_true_distances(view_corpus):
    """The drawn cloud is one view's points or both views' (every one of them a cached point,
    shifted to K behind their centroids), the queries' distances are the true object's at
    the same shift, and the turn is a yaw about z."""
    config = tiny(view_corpus)
    object_id, shard = next(iter(read_view_corpus(view_corpus).items()))
    asset = ObjectLibrary.default().load(object_id)
    target = object_targets(asset, shard, config, np.random.default_rng(0))
    np.testing.assert_allclose(target.phi, asset.sdf.query(target.queries_O), atol=1e-6)
    a = shard.arrays
    frames = {views: behind_view(a["p_OS"][list(views)], a["p_OC"][list(views)], a["shadow_depth"][list(views)],
                                 config.view_centre_offset).mean(axis=0) for views in ((0,), (1,), (0, 1))}
    for seed in range(4):
        points, normals, cameras, queries, phi = draw(target, config, np.random.default_rng(seed), turn=False)
        assert points.shape == (128, 3) and queries.shape == (32, 3) and cameras.shape == (2, 3)
        views, p_OK = next((v, p) for v, p in frames.items()
                           if np.allclose(asset.sdf.query(queries + p), phi, atol=1e-5))
        cached = np.concatenate([a["points_O"][i] for i in views])
        assert np.linalg.norm((points + p_OK)[:, None] - cached[None], axis=-1).min(axis=1).max() < 1e-5
        turned = draw(target, config, np.random.default_rng(seed), turn=True)
        np.testing.assert_allclose(np.linalg.norm(turned[0][:, :2], axis=1), np.linalg.norm(points[:, :2], axis=1),
                                   atol=1e-9)
        np.testing.assert_allclose(turned[0][:, 2], points[:, 2], atol=1e-9)


def test_a_small_run_trains_keeps_its_provenance_and_resumes_exactly(tmp_path, view_corpus, assert_resumes_exactly):
    config = tiny(view_corpus)
    directory = train(config, tmp_path / "run")
    model = ViewCompletion.from_pretrained(directory)
    ids = sorted(read_view_corpus(view_corpus))
    assert sorted(model.provenance.trained_on + model.provenance.selected_on) == ids
    assert model.provenance.selected_on and not set(model.provenance.trained_on) & set(model.provenance.selected_on)
    assert_resumes_exactly(train, config, tmp_path / "run")


@pytest.mark.parametrize("changes, words", [({"noise_share": (0.5,)}, "must pair up"),
                                            ({"queries_per_cloud": 5000}, "exceeds query_pool"),
                                            ({"two_view_fraction": 1.5}, "two_view_fraction")])
def test_a_bad_config_is_refused_by_field(view_corpus, changes, words):
    with pytest.raises(ValueError, match=words):
        dataclasses.replace(tiny(view_corpus), **changes)
