"""Fixtures of the trainer tests."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from learned.datasets.grasp_dataset import shard_paths
from learned.datasets.grasp_shards import read_shard, shard_name
from object_models import ObjectLibrary

SAMPLE = Path(__file__).parents[1] / "data" / "grasp_sample" / "heuristic"


@pytest.fixture
def assert_resumes_exactly(tmp_path):
    """``check(train, config, run_dir)``: a copy of the finished 8-step run ``run_dir``,
    interrupted after its checkpoint at step 4 (the later checkpoints, the model and the
    history removed), resumed with ``train(config, copy)``, ends with the same weights."""
    def check(train, config, run_dir):
        resumed = tmp_path / "resumed"
        shutil.copytree(run_dir, resumed)
        for name in ("checkpoint_0006", "checkpoint_0008", "model", "history.jsonl"):
            shutil.rmtree(resumed / name) if (resumed / name).is_dir() else (resumed / name).unlink()
        train(config, resumed)
        a = load_file(str(run_dir / "model" / "model.safetensors"))
        b = load_file(str(resumed / "model" / "model.safetensors"))
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    return check


@pytest.fixture(scope="module")
def view_corpus(tmp_path_factory):
    """Two one-sided views of each sample object, from +x and -x above it (no render: the points
    whose normals face the camera), as `palmgrasp dataset views` writes them."""
    from learned.datasets.view_shards import VIEW_DIR, ViewShard, write_view_shard
    root, library = tmp_path_factory.mktemp("view_corpus"), ObjectLibrary.default()
    directions = np.array([[1.0, 0.0, 0.5], [-1.0, 0.0, 0.5]]) / np.sqrt(1.25)
    for path in shard_paths(SAMPLE):
        object_id = read_shard(path).attrs["object_id"]
        asset = library.load(object_id)
        seen = [np.flatnonzero(asset.normals_O @ d > 0.2)[:300] for d in directions]
        arrays = {"points_O": np.stack([asset.points_O[i] for i in seen]),
                  "normals_O": np.stack([asset.normals_O[i] for i in seen]),
                  "p_OC": 0.5 * directions, "p_OS": np.stack([asset.points_O[i].mean(axis=0) for i in seen]),
                  "shadow_depth": np.array([0.03, 0.03]), "directions_O": directions,
                  "raw_points": np.array([300, 300])}
        write_view_shard(root / VIEW_DIR / shard_name(object_id), ViewShard({"object_id": object_id, "build_id": "t"},
                                                                             arrays))
    return root
