"""The view cache: each object's tabletop views rendered once, one checked shard per object,
resumable, a bad object recorded while the others go on; and its shards' reader."""

import dataclasses
import json

import h5py
import numpy as np
import pytest

from diagrams.cli import main
from diagrams.runs.view_cache import ViewCacheSettings, build_view_cache, view_directions
from diagrams.station.cameras import TABLETOP_ELEVATION, VIEW_DISTANCE
from learned.datasets.grasp_shards import shard_name
from learned.datasets.view_shards import VIEW_DIR, read_view_corpus, read_view_shard, view_shard_paths

OBJECTS = ("procedural/bottle_02", "ycb/048_hammer")  # training-pool objects of tests/data/grasp_sample


@pytest.fixture(scope="module")
def settings():
    return ViewCacheSettings(OBJECTS + ("procedural/no_such_object",), views=2)


@pytest.fixture(scope="module")
def cache(settings, tmp_path_factory):
    out = tmp_path_factory.mktemp("views")
    counts = build_view_cache(settings, out, workers=1, progress=False)
    return out, counts


def test_each_object_is_seen_from_above_in_one_checked_shard(cache, settings):
    out, counts = cache
    assert counts == {"objects": 2, "views": 4, "object_errors": 1}
    shards = read_view_corpus(out)
    assert sorted(shards) == sorted(OBJECTS)
    for object_id, shard in shards.items():
        a = shard.arrays
        assert a["points_O"].shape == (2, 1024, 3) and a["normals_O"].shape == (2, 1024, 3)
        np.testing.assert_allclose(a["directions_O"], view_directions(settings, object_id))
        elevation = np.arcsin(a["directions_O"][:, 2])
        assert np.all((TABLETOP_ELEVATION[0] - 1e-9 <= elevation) & (elevation <= TABLETOP_ELEVATION[1] + 1e-9))
        np.testing.assert_allclose(a["p_OC"], VIEW_DISTANCE * a["directions_O"], atol=1e-6)
        for view in range(2):
            toward_camera = a["p_OC"][view] - a["points_O"][view]
            assert np.mean(np.sum(a["normals_O"][view] * toward_camera, axis=1) > 0) > 0.95  # the seen side
            np.testing.assert_allclose(a["p_OS"][view], a["points_O"][view].mean(axis=0), atol=1e-5)
        assert np.all(a["shadow_depth"] > 0.005) and np.all(a["raw_points"] >= 1024)
    assert not np.allclose(*shards[OBJECTS[0]].arrays["directions_O"])  # two directions, not one twice


def test_a_bad_object_is_recorded_with_its_reason(cache):
    out, _ = cache
    errors = [json.loads(line) for line in (out / "errors.jsonl").read_text().splitlines()]
    assert [e["object_id"] for e in errors] == ["procedural/no_such_object"]
    assert "no_such_object" in errors[0]["reason"]


def test_a_resumed_cache_renders_nothing_again_and_another_cache_is_refused(cache, settings):
    out, counts = cache
    before = {p.name: p.stat().st_mtime_ns for p in view_shard_paths(out)}
    assert build_view_cache(settings, out, workers=1, progress=False) == counts
    assert {p.name: p.stat().st_mtime_ns for p in view_shard_paths(out)} == before
    with pytest.raises(ValueError, match="another view cache .*views"):
        build_view_cache(dataclasses.replace(settings, views=3), out, workers=1, progress=False)


def test_an_altered_or_foreign_shard_is_named(cache, tmp_path):
    out, _ = cache
    source = out / VIEW_DIR / shard_name(OBJECTS[0])
    altered = tmp_path / "altered.h5"
    altered.write_bytes(source.read_bytes())
    with h5py.File(altered, "r+") as f:
        f["shadow_depth"][0] = 1.0
    with pytest.raises(ValueError, match=f"view shard '{altered}': its checksum does not match"):
        read_view_shard(altered)
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["schema"] = "something else"
    with pytest.raises(ValueError, match=f"view shard '{foreign}': not a palmgrasp.view_shard v1 file"):
        read_view_shard(foreign)
    not_hdf5 = tmp_path / "text.h5"
    not_hdf5.write_text("no")
    with pytest.raises(ValueError, match="not a readable HDF5 file"):
        read_view_shard(not_hdf5)
    with pytest.raises(ValueError, match="no view shards .*make training-views"):
        read_view_corpus(tmp_path)


def test_the_command_renders_training_pool_objects_only(tmp_path, capsys):
    assert main(["dataset", "views", "--objects", "1", "--views", "1", "--out", str(tmp_path)]) == 0
    shards = read_view_corpus(tmp_path)
    from object_models import ObjectLibrary
    from object_models.holdout import training_pool
    assert len(shards) == 1 and set(shards) <= set(training_pool(ObjectLibrary.default()))
    assert "1 objects, 1 views, 0 object errors" in capsys.readouterr().out
    assert main(["dataset", "views", "--objects", "1", "--views", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--views 0: must be at least 1" in capsys.readouterr().err
