import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.runs.dataset_build import BuildSettings, build_dataset, dataset_info
from learned.grasp_dataset import GraspDataset, shard_paths
from learned.grasp_shards import FIELDS, TIMING_FIELDS, read_shard
from object_models import ObjectLibrary

OBJECTS = 3
GRASPS = 2


@pytest.fixture(scope="module")
def settings():
    seen = [i for i in ObjectLibrary.default().ids(split="seen") if i.startswith("procedural/")]
    ids = tuple(seen[k * len(seen) // OBJECTS] for k in range(OBJECTS))
    return BuildSettings("heuristic", "seen", objects=OBJECTS, grasps_per_object=GRASPS, candidates=4,
                         object_ids=ids)


def records(out):
    """Every shard's attributes and arrays, without timings, keyed by object id."""
    found = {}
    for path in shard_paths(out):
        shard = read_shard(path)
        arrays = {k: v.tolist() for k, v in shard.arrays.items() if k not in TIMING_FIELDS}
        found[shard.attrs["object_id"]] = (shard.attrs, json.dumps(arrays, sort_keys=True))
    return found


@pytest.fixture(scope="module")
def complete_build(settings, tmp_path_factory):
    out = tmp_path_factory.mktemp("complete")
    build_dataset(settings, out, workers=1, progress=False)
    return out


def test_build_writes_one_shard_per_object_with_the_schema(complete_build, settings):
    paths = shard_paths(complete_build)
    assert len(paths) == OBJECTS
    for path in paths:
        shard = read_shard(path)
        assert shard.num_grasps == GRASPS and set(shard.arrays) == set(FIELDS)
        assert shard.attrs["generator"] == "heuristic" and shard.attrs["split"] == "seen"
        assert shard.attrs["object_id"] in settings.object_ids and shard.attrs["protocol_version"] == "v1"
        a = shard.arrays
        assert a["pressure"].shape[1] == 424 and a["contact_wrenches"].shape[1:] == (16, 6)
        # Simulated grasps carry a signature; a grasp that held was pressed on by some taxel.
        assert np.all(a["simulated"] == np.isfinite(a["closed_at"]))
        assert np.all(a["pressure"][a["success"]].max(axis=1) > 0)
        assert np.all(np.isin(a["reason"], ["success", "dropped", "slipped", "penetration", "invalid", "sim_error"]))
        assert np.all(np.diff(a["score"]) <= 0)  # the generator's ranking order


def test_info_and_torch_dataset_agree_with_the_shards(complete_build):
    info = dataset_info(complete_build)
    assert info["objects"] == OBJECTS and info["grasps"] == OBJECTS * GRASPS
    assert sum(row["grasps"] for row in info["categories"].values()) == info["grasps"]
    dataset = GraspDataset(complete_build)
    assert len(dataset) == OBJECTS * GRASPS and dataset[0]["q"].shape == (29,)
    assert int(dataset.column("success").sum()) == info["successes"]
    held = GraspDataset(complete_build, success_only=True)
    assert len(held) == info["successes"] and bool(held.column("success").all()) if len(held) else True
    assert len(GraspDataset(complete_build, splits=("unseen",))) == 0


def test_killed_build_resumes_to_the_same_records(complete_build, settings, tmp_path):
    script = ("import sys; from diagrams.runs.dataset_build import BuildSettings, build_dataset; "
              f"build_dataset(BuildSettings(**{dataclasses.asdict(settings)!r}), sys.argv[1], workers=1, "
              "progress=False)")
    command = [sys.executable, "-c", script, str(tmp_path)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not shard_paths(tmp_path) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert 1 <= len(shard_paths(tmp_path)) < OBJECTS, "the build was not killed halfway"
    build_dataset(settings, tmp_path, workers=1, progress=False)
    assert records(tmp_path) == records(complete_build)
    assert not list(tmp_path.glob("shards/.*.tmp"))


def test_ray_build_gives_the_same_records_as_the_process_pool(complete_build, settings, tmp_path):
    pool, ray_out = tmp_path / "pool", tmp_path / "ray"
    build_dataset(settings, pool, workers=2, progress=False)
    build_dataset(settings, ray_out, workers=2, ray_address="local", progress=False)
    assert records(pool) == records(complete_build)
    assert records(ray_out) == records(complete_build)


def test_unknown_generator_is_refused():
    with pytest.raises(ValueError, match="--generator 'nope': unknown"):
        BuildSettings("nope", "seen", objects=1, grasps_per_object=1)


def test_directory_of_another_build_is_refused_untouched(complete_build, settings, tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    (other / "build.json").write_text((complete_build / "build.json").read_text())
    before = (other / "build.json").read_text()
    different = dataclasses.replace(settings, seed=1)
    with pytest.raises(ValueError, match="holds a different build's shards .*seed"):
        build_dataset(different, other, workers=1, progress=False)
    assert (other / "build.json").read_text() == before and not shard_paths(other)


def test_corrupt_shard_is_a_clear_error_and_is_not_overwritten(complete_build, settings, tmp_path):
    for name in ("build.json",):
        (tmp_path / name).write_text((complete_build / name).read_text())
    (tmp_path / "shards").mkdir()
    victim = shard_paths(complete_build)[0]
    broken = tmp_path / "shards" / victim.name
    broken.write_bytes(victim.read_bytes()[:1000])
    with pytest.raises(ValueError, match=f"shard '.*{victim.name}': corrupt"):
        build_dataset(settings, tmp_path, workers=1, progress=False)
    assert broken.stat().st_size == 1000 and len(shard_paths(tmp_path)) == 1
    assert main(["dataset", "info", str(tmp_path)]) == 2


def test_shards_without_a_manifest_are_refused(complete_build, settings, tmp_path):
    (tmp_path / "shards").mkdir()
    victim = shard_paths(complete_build)[0]
    (tmp_path / "shards" / victim.name).write_bytes(victim.read_bytes())
    with pytest.raises(ValueError, match="no build.json"):
        build_dataset(settings, tmp_path, workers=1, progress=False)


def test_cli_info_prints_counts_per_category(complete_build, capsys):
    assert main(["dataset", "info", str(complete_build)]) == 0
    printed = capsys.readouterr().out
    assert f"{OBJECTS * GRASPS}" in printed.splitlines()[-2] and "total" in printed
