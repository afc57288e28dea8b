from pathlib import Path

import h5py
import numpy as np
import pytest

from learned.datasets.grasp_dataset import GraspDataset, read_shards, shard_paths
from learned.datasets.grasp_shards import FIELDS, SCHEMA_VERSION, read_shard, shard_checksum, write_shard

SAMPLE = Path(__file__).parents[2] / "data" / "grasp_sample"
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


def copy_of_sample_shard(tmp_path) -> Path:
    path = tmp_path / "shard.h5"
    path.write_bytes(shard_paths(BUILDS[0])[0].read_bytes())
    return path


def test_a_flipped_success_bit_is_caught_by_the_checksum(tmp_path):
    path = copy_of_sample_shard(tmp_path)
    with h5py.File(path, "r+") as f:
        success, reason = f["success"][()], f["reason"].asstr()[()]
        row = int(np.flatnonzero(~success)[0])
        success[row] = True
        f["success"][...] = success
        del f["reason"]  # keep success and reason agreeing, so that only the checksum can tell
        reason[row] = "success"
        f.create_dataset("reason", data=reason.astype(object), dtype=h5py.string_dtype())
    with pytest.raises(ValueError, match=f"shard '{path}': corrupt, its contents do not match its checksum"):
        read_shard(path)


def test_a_changed_attribute_is_caught_by_the_checksum(tmp_path):
    path = copy_of_sample_shard(tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["split"] = "unseen"
    with pytest.raises(ValueError, match="do not match its checksum"):
        read_shard(path)


def test_success_disagreeing_with_reason_is_refused_naming_the_shard_and_row(tmp_path):
    shard = read_shard(shard_paths(BUILDS[0])[0])
    row = int(np.flatnonzero(shard.arrays["success"])[0])
    shard.arrays["reason"][row] = "dropped"
    with pytest.raises(ValueError, match=f"row {row}: success=True contradicts reason 'dropped'"):
        write_shard(tmp_path / "bad.h5", shard)
    assert not list(tmp_path.iterdir())
    # A file written with a checksum over the contradiction is still refused on reading.
    shard.arrays["reason"][row] = "success"
    write_shard(tmp_path / "bad.h5", shard)
    shard.arrays["reason"][row] = "dropped"
    with h5py.File(tmp_path / "bad.h5", "r+") as f:
        del f["reason"]
        f.create_dataset("reason", data=shard.arrays["reason"].astype(object), dtype=h5py.string_dtype())
        f.attrs["checksum"] = shard_checksum(shard.attrs, shard.arrays)
    with pytest.raises(ValueError, match=f"shard '.*bad.h5': row {row}: success=True contradicts"):
        read_shard(tmp_path / "bad.h5")


def test_a_shard_round_trips_and_a_version_1_shard_is_refused(tmp_path):
    shard = read_shard(shard_paths(BUILDS[0])[0])
    write_shard(tmp_path / "copy.h5", shard)
    again = read_shard(tmp_path / "copy.h5")
    assert again.attrs["checksum"] == shard.attrs["checksum"] == shard_checksum(shard.attrs, shard.arrays)
    with h5py.File(tmp_path / "copy.h5", "r+") as f:
        f.attrs["schema_version"] = 1
    with pytest.raises(ValueError, match=f"not a palmgrasp.grasp_shard v{SCHEMA_VERSION} file .* v1"):
        read_shard(tmp_path / "copy.h5")


def test_a_version_2_shard_reads_as_version_3_with_defaults():
    # A shard written before joint_angles and perturbation existed (schema v2, its own checksum).
    shard = read_shard(Path(__file__).parents[2] / "data" / "grasp_shard_v2.h5")
    assert shard.attrs["schema_version"] == 2 and set(shard.arrays) == set(FIELDS)
    assert np.isnan(shard.arrays["joint_angles"]).all() and shard.arrays["joint_angles"].shape == (8, 20)
    assert list(shard.arrays["perturbation"]) == ["none"] * 8
