"""``palmgrasp eval --objects-dir``: a folder of a user's meshes under the same protocol."""

import concurrent.futures
import json
import multiprocessing

import pytest
import trimesh

from diagrams.cli import main
from diagrams.runs.objects import worker_context

FLAGS = ["--method", "heuristic", "--grasps", "1", "--candidates", "4", "--no-disturbance", "--workers", "1"]


@pytest.fixture
def objects_dir(tmp_path):
    folder = tmp_path / "meshes"
    (folder / "cans").mkdir(parents=True)
    trimesh.creation.capsule(height=0.08, radius=0.033, count=[16, 16]).export(folder / "cans" / "tall.stl")
    trimesh.creation.box([0.06, 0.06, 0.12]).export(folder / "brick.obj")
    sheet = trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0.01]], [[0, 1, 2], [1, 3, 2]])
    sheet.export(folder / "cans" / "torn.ply")
    (folder / "README.txt").write_text("not a mesh: ignored")
    return folder


def test_eval_runs_every_mesh_of_the_folder_and_records_the_bad_one(tmp_path, objects_dir, capsys):
    out = tmp_path / "run"
    assert main(["eval", "--objects-dir", str(objects_dir), "--out", str(out)] + FLAGS) == 0
    records = [json.loads(line) for line in (out / "grasps.jsonl").read_text().splitlines()]
    assert {(r["object_id"], r["category"], r["split"], r["source"]) for r in records} == {
        ("user/cans/tall", "cans", "user", "user"), ("user/brick", "brick", "user", "user")}
    errors = [json.loads(line) for line in (out / "errors.jsonl").read_text().splitlines()]
    assert [e["object_id"] for e in errors] == ["user/cans/torn"]
    assert "torn.ply': object 'user/cans/torn': mesh is not watertight" in errors[0]["reason"]
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["by_source"]) == ["user"] and summary["grasps"] == 2 and summary["object_errors"] == 1
    assert summary["split"] == "user"
    run = json.loads((out / "run.json").read_text())
    assert run["objects"] == 3 and run["object_ids"] == ["user/brick", "user/cans/tall", "user/cans/torn"]
    assert sorted(run["objects_dir_files"]) == ["brick.obj", "cans/tall.stl", "cans/torn.ply"]
    capsys.readouterr()

    assert main(["eval", "--objects-dir", str(objects_dir), "--out", str(out)] + FLAGS) == 0  # resumes: no new work
    assert len((out / "grasps.jsonl").read_text().splitlines()) == 2
    trimesh.creation.box([0.05, 0.05, 0.1]).export(objects_dir / "brick.obj")  # a changed file
    assert main(["eval", "--objects-dir", str(objects_dir), "--out", str(out)] + FLAGS) == 2
    assert "differs in: objects_dir_files" in capsys.readouterr().err


def _load_in_worker(objects_dir: str, object_id: str) -> str:
    objects, _ = worker_context(objects_dir)
    return str(objects.load(object_id).mesh_path)


def test_a_spawned_worker_loads_a_user_object_from_the_cache(objects_dir):
    here = str(worker_context(str(objects_dir))[0].load("user/cans/tall").mesh_path)
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        assert pool.submit(_load_in_worker, str(objects_dir), "user/cans/tall").result() == here


@pytest.mark.parametrize("flags, message", [
    (["--split", "seen"], "evaluates every mesh in it; not with --split or --objects"),
    (["--objects", "2"], "evaluates every mesh in it; not with --split or --objects"),
], ids=["split", "objects"])
def test_objects_dir_excludes_split_and_objects(tmp_path, objects_dir, capsys, flags, message):
    assert main(["eval", "--objects-dir", str(objects_dir), "--out", str(tmp_path / "run")] + FLAGS + flags) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_eval_needs_a_split_or_a_folder_and_names_an_empty_folder(tmp_path, capsys):
    assert main(["eval", "--out", str(tmp_path / "run")] + FLAGS) == 2
    assert "--split and --objects are required (or --objects-dir DIR instead of both)" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["eval", "--objects-dir", str(tmp_path / "empty"), "--out", str(tmp_path / "run")] + FLAGS) == 2
    assert "no .stl, .obj, .ply file in it" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
