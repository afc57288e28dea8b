"""``palmgrasp grasp --mesh``: a procedurally made STL end to end, and its bad inputs."""

import json
import re

import numpy as np
import pytest
import trimesh

from diagrams.cli import main
from diagrams.runs.own_object import grasp_own_object
from hand_models import HandSpec, grasp_to_rigid_transform

FAST = ["--method", "heuristic", "--grasps", "2", "--candidates", "8"]


@pytest.fixture
def can_stl(tmp_path):
    path = tmp_path / "my can.stl"
    trimesh.creation.capsule(height=0.08, radius=0.033, count=[16, 16]).export(path)
    return path


def test_grasp_on_an_own_mesh_executes_the_grasps_and_writes_the_files(tmp_path, can_stl, capsys):
    out = tmp_path / "out"
    assert main(["grasp", "--mesh", str(can_stl), "--out", str(out)] + FAST) == 0
    report = json.loads((out / "grasps.json").read_text())
    assert (report["object_id"], report["method"], report["simulated"]) == ("user/my can", "heuristic", True)
    hand = HandSpec.load()
    assert [g["rank"] for g in report["grasps"]] == [0, 1]
    for grasp in report["grasps"]:
        X_OH, theta = grasp_to_rigid_transform(np.array(grasp["q"]))
        assert np.allclose(grasp["X_OH"], X_OH.GetAsMatrix4())
        assert list(grasp["joints"]) == list(hand.joint_names)
        assert np.allclose(list(grasp["joints"].values()), theta)
        assert isinstance(grasp["success"], bool) and grasp["reason"]
        assert grasp["success"] == (grasp["reason"] == "success")
        assert grasp["displacement"] is None or grasp["displacement"] >= 0
        assert "meshcat" in (out / f"grasp_{grasp['rank']}_replay.html").read_text().lower()
    assert any(g["success"] for g in report["grasps"]), "the heuristic holds a can-sized capsule"
    assert (out / "grasp_0_final.png").stat().st_size > 10_000
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("grasp 0: ") and lines[1].startswith("grasp 1: ")
    assert lines[2].startswith("user/my can, heuristic: ") and "grasps held" in lines[2] and lines[2].endswith(" s)")


def test_no_sim_proposes_the_same_grasps_without_outcomes(tmp_path, can_stl):
    simulated = grasp_own_object(can_stl, method="heuristic", grasps=2, candidates=8, out=tmp_path / "a")
    proposed = grasp_own_object(can_stl, method="heuristic", grasps=2, candidates=8, out=tmp_path / "b", sim=False)
    assert [g["q"] for g in proposed] == [g["q"] for g in simulated]  # the object's own seed: the same request
    assert all("success" not in g and "replay" not in g for g in proposed)
    assert (tmp_path / "b" / "grasp_0_pregrasp.png").stat().st_size > 10_000


def sheet() -> trimesh.Trimesh:
    return trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0.01]], [[0, 1, 2], [1, 3, 2]])


@pytest.mark.parametrize("name, make, flags, message", [
    ("junk.ply", lambda p: p.write_text("hello world\n"), [], r"not a readable mesh \(ValueError"),
    ("empty.obj", lambda p: p.write_text("# nothing\n"), [], "holds no triangles"),
    ("sheet.stl", lambda p: sheet().export(p), [], r"mesh is not watertight \(4 open edges"),
    ("big.stl", lambda p: trimesh.creation.box([80.0, 60.0, 120.0]).export(p), [],
     "largest extent 120 m at --scale 1 .*; looks like millimetres, pass --scale 0.001"),
    ("missing.stl", lambda p: None, [], "no such file"),
    ("box.stl", lambda p: trimesh.creation.box([0.05] * 3).export(p), ["--grasps", "3", "--candidates", "2"],
     "need --grasps > 0 and --candidates >= --grasps; got 3, 2"),
], ids=["unreadable", "empty", "not-watertight", "millimetres", "missing", "budget"])
def test_a_bad_input_exits_2_with_one_line_naming_it(tmp_path, capsys, name, make, flags, message):
    path = tmp_path / name
    make(path)
    out = tmp_path / "out"
    assert main(["grasp", "--mesh", str(path), "--out", str(out), "--method", "heuristic"] + flags) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("palmgrasp grasp: error: ")
    assert re.search(message, err)
    if name != "box.stl":
        assert f"mesh file '{path}'" in err
    assert not out.exists()


def test_a_reused_out_keeps_only_this_calls_grasp_files(tmp_path, can_stl):
    out = tmp_path / "out"
    grasp_own_object(can_stl, method="heuristic", grasps=3, candidates=8, out=out, sim=False)
    grasp_own_object(can_stl, method="heuristic", grasps=1, candidates=8, out=out, sim=False)
    assert sorted(p.name for p in out.glob("grasp_*")) == ["grasp_0_pregrasp.png"]
    assert len(json.loads((out / "grasps.json").read_text())["grasps"]) == 1
