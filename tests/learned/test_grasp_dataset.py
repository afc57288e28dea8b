from pathlib import Path

import numpy as np
import pytest

from learned.grasp_dataset import GraspDataset, read_shards, shard_paths
from learned.grasp_shards import FIELDS, SCHEMA_VERSION, read_shard

SAMPLE = Path(__file__).parents[1] / "data" / "grasp_sample"
BUILDS = [SAMPLE / "heuristic", SAMPLE / "force-closure"]


def test_committed_sample_reads_with_the_current_schema():
    shards = read_shards(BUILDS)
    assert len(shards) == 6
    for shard in shards:
        assert shard.attrs["split"] == "seen" and shard.attrs["protocol_version"] == "v1"
        assert shard.attrs["generator"] in ("heuristic", "force-closure") and shard.attrs["code_version"]
        assert set(shard.arrays) == set(FIELDS) and shard.num_grasps == 8
        a = shard.arrays
        assert np.all(a["reason"][a["success"]] == "success")
        # A taxel normal is stored only where the taxel is pressed.
        assert np.all((np.linalg.norm(a["n_O"], axis=-1) > 0) == (a["pressure"] > 0))
    assert read_shard(shard_paths(BUILDS[0])[0]).attrs["schema_version"] == SCHEMA_VERSION


def test_dataset_over_two_builds_filters_by_split_and_success():
    everything = GraspDataset(BUILDS)
    assert len(everything) == 48 and len(everything.object_ids) == 3  # both builds chose the same objects
    assert sorted(set(everything.generators)) == ["force-closure", "heuristic"]
    held = GraspDataset(BUILDS, splits=("seen",), success_only=True)
    assert len(held) == int(everything.column("success").sum()) and bool(held.column("success").all())
    item = held[0]
    assert item["q"].shape == (29,) and item["pressure"].shape == (424,) and item["contact_wrenches"].shape == (16, 6)
    assert 0 <= int(item["object_index"]) < 3


def test_a_directory_without_shards_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="no shards under"):
        GraspDataset(tmp_path)
