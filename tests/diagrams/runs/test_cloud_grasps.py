import json

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.runs.cloud_grasps import cloud_methods, grasps_from_cloud, read_cloud_file
from diagrams.station.cameras import estimate_normals


def write_ply(path, points, normals=None):
    names = ["x", "y", "z"] + (["nx", "ny", "nz"] if normals is not None else [])
    rows = points if normals is None else np.hstack([points, normals])
    header = ["ply", "format ascii 1.0", f"element vertex {len(points)}",
              *[f"property float {n}" for n in names], "end_header"]
    path.write_text("\n".join(header + [" ".join(f"{v:.9g}" for v in row) for row in rows]) + "\n")
    return path


def test_only_cloud_methods_run_from_a_cloud_and_others_say_why(hand, can):
    assert set(cloud_methods()) == {"palm-diffusion", "diffusion-unanchored"}
    with pytest.raises(ValueError, match="'force-closure' needs the object's model .* from a cloud: "):
        grasps_from_cloud("force-closure", can.points_O, can.normals_O, hand, 8, 2, seed=0)


def test_grasps_follow_the_cloud_they_were_planned_on(hand, can):
    """Planned in the cloud frame K: the same cloud moved by t gives the same grasps moved by t."""
    t = np.array([0.3, -0.2, 0.1])
    here = grasps_from_cloud("palm-diffusion", can.points_O, can.normals_O, hand, 16, 4, seed=3)
    there = grasps_from_cloud("palm-diffusion", can.points_O + t, can.normals_O, hand, 16, 4, seed=3)
    assert here.q.shape == (4, 29)
    assert np.allclose(there.q[:, :3], here.q[:, :3] + t, atol=1e-5) and np.allclose(there.q[:, 3:], here.q[:, 3:],
                                                                                      atol=1e-5)
    assert np.all(np.diff(here.scores) <= 0)


def test_cloud_files_with_and_without_normals(tmp_path, can):
    points, normals = can.points_O, can.normals_O
    read_points, read_normals = read_cloud_file(write_ply(tmp_path / "with.ply", points, normals))
    assert np.allclose(read_points, points, atol=1e-6) and np.allclose(read_normals, normals, atol=1e-6)
    _, estimated = read_cloud_file(write_ply(tmp_path / "bare.ply", points))
    assert np.mean((estimated * normals).sum(axis=1) > 0.8) > 0.85  # a convex can: away from the centroid works
    np.savez(tmp_path / "cloud.npz", points=points, viewpoint=np.array([0.0, 0.0, 1.0]))
    _, toward = read_cloud_file(tmp_path / "cloud.npz")
    assert np.all(np.sum(toward * (np.array([0.0, 0.0, 1.0]) - points), axis=1) >= 0)
    assert np.allclose(np.linalg.norm(estimate_normals(points), axis=1), 1.0)


def bad_file(folder, kind, points, normals):
    """A cloud file with one defect."""
    if kind == "missing":
        return folder / "missing.ply"
    if kind == "suffix":
        (folder / "cloud.xyz").write_text("1 2 3")
        return folder / "cloud.xyz"
    if kind == "junk":
        (folder / "junk.ply").write_bytes(b"not a ply")
        return folder / "junk.ply"
    with_nan = np.where(np.arange(len(points))[:, None] == 3, np.nan, points)
    arrays = {"other": {"xyz": points}, "nan": {"points": with_nan},
              "zero": {"points": points, "normals": 0 * normals}, "few": {"points": points[:5]},
              "flat": {"points": points * [1, 1, 0]}}[kind]
    np.savez(folder / f"{kind}.npz", **arrays)
    return folder / f"{kind}.npz"


@pytest.mark.parametrize("kind, message", [
    ("missing", "no such file"), ("suffix", "expected one of"), ("junk", "unreadable"), ("other", "no 'points'"),
    ("nan", "NaN or infinite"), ("zero", "zero length"), ("few", "5 points"), ("flat", "on a plane"),
])
def test_bad_cloud_files_are_errors_naming_the_file(tmp_path, can, kind, message):
    path = bad_file(tmp_path, kind, can.points_O, can.normals_O)
    with pytest.raises(ValueError, match=message) as error:
        read_cloud_file(path)
    assert path.name in str(error.value)


def test_cli_grasp_cloud_writes_grasps_in_the_files_frame(tmp_path, can, capsys):
    cloud = write_ply(tmp_path / "can.ply", can.points_O + [0.0, 0.0, 0.5], can.normals_O)
    assert main(["grasp", "--cloud", str(cloud), "--grasps", "3", "--candidates", "16", "--out",
                 str(tmp_path / "out")]) == 0
    written = json.loads((tmp_path / "out" / "grasps.json").read_text())
    assert written["simulated"] is False and len(written["grasps"]) == 3
    assert np.allclose(written["p_FK"], can.points_O.mean(axis=0) + [0.0, 0.0, 0.5], atol=1e-6)
    X_FH = np.array(written["grasps"][0]["X_FH"])
    assert np.allclose(X_FH[:3, 3], written["grasps"][0]["q"][:3])
    assert main(["grasp", "--cloud", str(cloud), "--method", "heuristic", "--out", str(tmp_path / "no")]) == 2
    assert "'heuristic' needs the object's model" in capsys.readouterr().err
