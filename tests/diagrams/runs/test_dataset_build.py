import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.runs import dataset_build
from diagrams.runs.dataset_build import BuildSettings, build_dataset, dataset_info
from learned.datasets.grasp_dataset import GraspDataset, shard_paths
from learned.datasets.grasp_shards import FIELDS, TIMING_FIELDS, read_shard
from learned.refiner.perturbation import STEP
from object_models import ObjectLibrary
from object_models.holdout import training_pool

OBJECTS = 3
GRASPS = 2
PERTURBED = 1  # grasps per object also run perturbed, once per kind
ROWS = GRASPS + 2 * PERTURBED


@pytest.fixture(scope="module")
def settings():
    seen = [i for i in ObjectLibrary.default().ids(split="seen") if i.startswith("procedural/")]
    ids = tuple(seen[k * len(seen) // OBJECTS] for k in range(OBJECTS))
    return BuildSettings("heuristic", "seen", objects=OBJECTS, grasps_per_object=GRASPS, candidates=4,
                         object_ids=ids, perturbed_grasps=PERTURBED)


def records(out):
    """Every shard's attributes and arrays, without timings (nor the checksum, which covers
    them), keyed by object id."""
    found = {}
    for path in shard_paths(out):
        shard = read_shard(path)
        arrays = {k: v.tolist() for k, v in shard.arrays.items() if k not in TIMING_FIELDS}
        attrs = {k: v for k, v in shard.attrs.items() if k != "checksum"}
        found[shard.attrs["object_id"]] = (attrs, json.dumps(arrays, sort_keys=True))
    return found


@pytest.fixture(scope="module")
def complete_build(settings, tmp_path_factory):
    out = tmp_path_factory.mktemp("complete")
    build_dataset(settings, out, workers=1, progress=False)
    return out


def test_build_json_records_the_generators_weights(complete_build, tmp_path, monkeypatch):
    assert json.loads((complete_build / "build.json").read_text())["weights"] == {}  # the heuristic has none
    from diagrams.methods.diffusion import PalmDiffusionMethod
    from diagrams.runs.manifest import load_method
    from learned.pretrained import SHIPPED_WEIGHTS
    from learned.tensor_files import file_sha256
    _, weights = load_method("palm-diffusion", "--generator")
    assert weights == {name: file_sha256(SHIPPED_WEIGHTS / name / "model.safetensors")
                       for name in ("palm_diffusion", "where2grasp")}
    missing = tmp_path / "gone"
    monkeypatch.setattr(PalmDiffusionMethod, "weights", missing)
    with pytest.raises(ValueError, match=f"--generator 'palm-diffusion': its weights cannot be loaded: .*'{missing}'"):
        build_dataset(BuildSettings("palm-diffusion", "seen", objects=1, grasps_per_object=1), tmp_path / "out",
                      workers=1, progress=False)
    assert not (tmp_path / "out").exists()


def test_build_writes_one_shard_per_object_with_the_schema(complete_build, settings):
    paths = shard_paths(complete_build)
    assert len(paths) == OBJECTS
    for path in paths:
        shard = read_shard(path)
        assert shard.num_grasps == ROWS and set(shard.arrays) == set(FIELDS)
        assert shard.attrs["generator"] == "heuristic" and shard.attrs["split"] == "seen"
        assert shard.attrs["object_id"] in settings.object_ids and shard.attrs["protocol_version"] == "v1"
        a = shard.arrays
        assert a["pressure"].shape[1] == 424 and a["contact_wrenches"].shape[1:] == (16, 6)
        # Simulated grasps carry a signature; a grasp that held was pressed on by some taxel.
        assert np.all(a["simulated"] == np.isfinite(a["closed_at"]))
        assert np.all(a["pressure"][a["success"]].max(axis=1) > 0)
        assert np.all(np.isin(a["reason"], ["success", "dropped", "slipped", "penetration", "invalid", "sim_error"]))
        generated = a["perturbation"] == "none"
        assert np.all(np.diff(a["score"][generated]) <= 0)  # the generator's ranking order
        # The generator's grasps first, then one joints and one pose move of a picked grasp.
        assert list(a["perturbation"]) == ["none"] * GRASPS + ["joints", "pose"]
        assert list(a["grasp_index"]) == [0, 1, *[a["grasp_index"][GRASPS]] * 2]
        source = a["q"][a["grasp_index"][GRASPS]]
        joints_move, pose_move = a["q"][GRASPS] - source, a["q"][GRASPS + 1] - source
        assert np.all(joints_move[:9] == 0) and 0 < np.abs(joints_move[9:]).max() <= STEP.joint_rad + 1e-9
        assert 0 < np.abs(pose_move[:3]).max() <= STEP.position_m + 1e-9
        # The settled joint angles are the closed hand's, not the commanded preshape.
        sim = a["simulated"]
        assert np.all(np.isfinite(a["joint_angles"])) and np.all(a["joint_angles"][~sim] == 0)
        assert np.all(np.abs(a["joint_angles"][sim] - a["q"][sim, 9:]).max(axis=1) > 1e-3)


def test_info_and_torch_dataset_agree_with_the_shards(complete_build):
    shards = [read_shard(path) for path in shard_paths(complete_build)]
    generated = [s.arrays["success"][s.arrays["perturbation"] == "none"] for s in shards]
    successes = sum(int(g.sum()) for g in generated)
    assert 0 < successes < OBJECTS * GRASPS, "the sample needs grasps that held and grasps that failed"
    info = dataset_info(complete_build)
    assert info["objects"] == OBJECTS and info["grasps"] == OBJECTS * GRASPS and info["successes"] == successes
    assert info["success_ratio"] == successes / (OBJECTS * GRASPS)
    all_successes = sum(int(s.arrays["success"].sum()) for s in shards)
    assert info["perturbed"]["grasps"] == OBJECTS * 2 * PERTURBED
    assert info["perturbed"]["successes"] == all_successes - successes
    for shard, held in zip(shards, generated):
        row = info["categories"][shard.attrs["category"]]
        assert row["successes"] >= int(held.sum()) and row["grasps"] >= len(held)
    assert sum(row["grasps"] for row in info["categories"].values()) == info["grasps"]
    dataset = GraspDataset(complete_build)
    assert len(dataset) == OBJECTS * ROWS and dataset[0]["q"].shape == (29,)
    assert int(dataset.column("success").sum()) == all_successes
    assert len(GraspDataset(complete_build, perturbed=False)) == OBJECTS * GRASPS
    held = GraspDataset(complete_build, success_only=True)
    ordered = sorted(shards, key=lambda s: s.attrs["object_id"])
    for name in ("q", "pressure", "joint_angles"):
        expected = np.concatenate([s.arrays[name][s.arrays["success"]] for s in ordered])
        np.testing.assert_allclose(held.columns((name,))[name].numpy(), expected, rtol=1e-6)
    assert len(held) == all_successes and bool(held.column("success").all())
    item = dataset[len(dataset) - 1]  # one row read alone from its shard agrees with the shard
    np.testing.assert_allclose(item["pressure"].numpy(), ordered[-1].arrays["pressure"][-1])
    np.testing.assert_allclose(item["joint_angles"].numpy(), ordered[-1].arrays["joint_angles"][-1])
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


def test_ray_build_gives_the_same_records_as_one_process(complete_build, settings, tmp_path):
    build_dataset(settings, tmp_path, workers=2, ray_address="local", progress=False)
    assert records(tmp_path) == records(complete_build)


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
    lines = printed.splitlines()
    assert f"{OBJECTS * GRASPS}" in lines[-3] and "total" in lines[-3]
    assert lines[-2].startswith("perturbed grasps") and f"{OBJECTS * 2 * PERTURBED}" in lines[-2]


def cli_build(out, *extra):
    return main(["dataset", "build", "--generator", "heuristic", "--split", "seen", "--objects", "1",
                 "--grasps-per-object", "1", "--out", str(out), *extra])


def error_line(capsys):
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.fixture(scope="module")
def typo_config(tmp_path_factory):
    from diagrams.station.config import DEFAULT_STATION_YAML
    folder = tmp_path_factory.mktemp("configs")
    text = DEFAULT_STATION_YAML.read_text()
    (folder / "typo.yaml").write_text(text.replace("time_step:", "time_stp:", 1))
    (folder / "v9.yaml").write_text(text.replace("version: v1", "version: v9", 1))
    (folder / "friction.yaml").write_text("contact:\n  friction: -1\n")
    (folder / "lcm.yaml").write_text("hand_driver: !LcmHandDriver {}\n")
    return folder


@pytest.mark.parametrize("extra, message", [
    (["--workers", "-4"], "--workers -4: must be at least 1"),
    (["--workers", "0"], "--workers 0: must be at least 1"),
    (["--config", "typo.yaml"], "typo.yaml: The fields \\['time_stp'\\] were unknown"),
    (["--config", "v9.yaml"], "protocol version 'v9' is not the one this code implements"),
    (["--config", "friction.yaml"], "friction.yaml: contact.friction -1.0: must be a finite number >= 0"),
    (["--config", "lcm.yaml"], "--config: hand_driver is an !LcmHandDriver"),
    (["--ray-address", "bogus"], "--ray-address 'bogus': cannot connect \\(ValueError: Invalid address format"),
])
def test_run_wide_settings_are_checked_before_anything_is_written(tmp_path, typo_config, capsys, extra, message):
    extra = [str(typo_config / e) if e.endswith(".yaml") else e for e in extra]
    out = tmp_path / "out"
    assert cli_build(out, *extra) == 2
    assert re.search(message, error_line(capsys)) and not out.exists()


def test_build_refuses_an_eval_directory_and_a_file_untouched(tmp_path, capsys):
    (tmp_path / "run.json").write_text('{"method": "heuristic"}')
    (tmp_path / "grasps.jsonl").write_text("")
    assert cli_build(tmp_path) == 2
    assert "holds an eval run (run.json, grasps.jsonl), not a dataset build" in error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grasps.jsonl", "run.json"]
    (tmp_path / "notes.txt").write_text("mine")
    assert cli_build(tmp_path / "notes.txt") == 2
    assert "--out '" in error_line(capsys) and (tmp_path / "notes.txt").read_text() == "mine"


def test_objects_of_another_split_are_refused(settings, tmp_path):
    unseen = ObjectLibrary.default().ids(split="unseen")[0]
    wrong = dataclasses.replace(settings, object_ids=(settings.object_ids[0], unseen))
    with pytest.raises(ValueError, match=f"not of the 'seen' split: \\['{unseen}'\\]"):
        build_dataset(wrong, tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()


def test_a_run_wide_failure_in_a_worker_stops_the_build_and_is_not_an_object_error(settings, tmp_path, monkeypatch):
    def no_hand():
        raise FileNotFoundError("hand model 'hand.sdf': no such file")

    monkeypatch.setattr(dataset_build, "worker_context", no_hand)
    with pytest.raises(FileNotFoundError, match="hand model"):
        build_dataset(settings, tmp_path, workers=1, progress=False)
    assert not (tmp_path / "errors.jsonl").exists() and not shard_paths(tmp_path)


@pytest.mark.parametrize("content", ["eval", "empty"])
def test_info_on_a_directory_that_is_not_a_build_is_an_error(tmp_path, capsys, content):
    if content == "eval":
        (tmp_path / "run.json").write_text("{}")
    assert main(["dataset", "info", str(tmp_path)]) == 2
    expected = "holds an eval run, not a dataset build" if content == "eval" else "holds no build.json"
    assert expected in error_line(capsys) and capsys.readouterr().out == ""
    assert main(["dataset", "info", str(tmp_path / "missing")]) == 2
    assert "does not exist" in error_line(capsys)


def test_training_pool_builds_take_pool_objects_only(tmp_path, capsys):
    out = tmp_path / "pool"
    assert main(["dataset", "build", "--generator", "heuristic", "--split", "seen", "--training-pool", "--sources",
                 "procedural", "--objects", "1", "--grasps-per-object", "1", "--out", str(out), "--workers", "1"]) == 0
    (object_id,) = json.loads((out / "build.json").read_text())["object_ids"]
    assert object_id.startswith("procedural/") and object_id in training_pool(ObjectLibrary.default())
    capsys.readouterr()
    for extra, message in [(["--split", "unseen", "--training-pool"], "needs --split seen"),
                           (["--split", "seen", "--sources", "ycb", "--objects", "1"],
                            "--sources: only with --training-pool"),
                           (["--split", "seen"], "--objects is required"),
                           (["--split", "seen", "--training-pool", "--objects", "100000"], "the training pool has"),
                           (["--split", "seen", "--training-pool", "--sources", "cad"], "sources \\['cad'\\]")]:
        assert main(["dataset", "build", "--generator", "heuristic", *extra, "--grasps-per-object", "1",
                     "--out", str(tmp_path / "refused")]) == 2
        assert re.search(message, error_line(capsys)) and not (tmp_path / "refused").exists()
