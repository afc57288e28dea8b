import json

import numpy as np
import pytest
import trimesh

from diagrams.cli import main
from diagrams.protocol.verifier import GraspVerifier
from diagrams.runs.cloud_grasps import (
    VerifierInCloudFrame,
    cloud_methods,
    grasps_from_cloud,
    load_cloud_file,
    read_cloud_file,
)
from diagrams.station.cameras import estimate_normals
from diagrams.station.config import load_station_config
from learned.points.cloud_checks import MAX_POINTS, downsample_index
from learned.points.free_space import DepthView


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


def test_a_sparse_cloud_is_planned_from(hand, can):
    """40 points (a small object far from the camera): fewer than either model's encoder sees,
    more than `check_cloud`'s minimum; palm-diffusion plans from it."""
    keep = np.random.default_rng(0).choice(len(can.points_O), 40, replace=False)
    ranked = grasps_from_cloud("palm-diffusion", can.points_O[keep], can.normals_O[keep], hand, 16, 4, seed=0)
    assert ranked.q.shape == (4, 29) and np.all(np.isfinite(ranked.q)) and np.all(np.diff(ranked.scores) <= 0)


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


def test_a_ply_seen_from_a_given_viewpoint_reads_as_the_npz_that_carries_it(tmp_path, can, capsys):
    """``--viewpoint`` gives a PLY (bare points) the camera an NPZ carries: the same normals and
    the same view; a file that carries one too is refused, and so is a viewpoint for a mesh."""
    points, viewpoint = can.points_O, [0.0, 0.0, 1.0]
    np.savez(tmp_path / "seen.npz", points=points, viewpoint=viewpoint)
    carried = load_cloud_file(tmp_path / "seen.npz")
    given = load_cloud_file(write_ply(tmp_path / "seen.ply", points), viewpoint=viewpoint)
    assert np.allclose(given.points, carried.points, atol=1e-6) and np.allclose(given.viewpoint, viewpoint)
    assert np.mean(np.sum(given.normals * carried.normals, axis=1) > 0.99) > 0.99
    assert len(given.views) == 1 and np.allclose(given.views[0].depth, carried.views[0].depth, atol=1e-5)
    assert load_cloud_file(tmp_path / "seen.ply").views == ()
    with pytest.raises(ValueError, match=r"seen.npz': the file gives a viewpoint \[0.0, 0.0, 1.0\] and so does "
                                         r"--viewpoint; give one"):
        load_cloud_file(tmp_path / "seen.npz", viewpoint=viewpoint)
    with pytest.raises(ValueError, match=r"seen.ply': viewpoint \[nan, 0.0, 1.0\] is not finite"):
        load_cloud_file(tmp_path / "seen.ply", viewpoint=[np.nan, 0.0, 1.0])
    assert main(["grasp", "--mesh", str(tmp_path / "can.stl"), "--viewpoint", "0", "0", "1",
                 "--out", str(tmp_path / "out")]) == 2
    assert "--viewpoint is the camera's position for --cloud; a mesh has no viewpoint" in capsys.readouterr().err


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
    if kind == "npy":  # an array saved with numpy.save, renamed
        np.save(folder / "points.npy", points)
        return (folder / "points.npy").rename(folder / "npy.npz")
    with_nan = np.where(np.arange(len(points))[:, None] == 3, np.nan, points)
    arrays = {"other": {"xyz": points}, "nan": {"points": with_nan},
              "zero": {"points": points, "normals": 0 * normals}, "few": {"points": points[:5]},
              "line": {"points": points * [1, 0, 0]},
              "nan-viewpoint": {"points": points, "viewpoint": [np.nan, 0.0, 1.0]},
              "viewpoint-shape": {"points": points, "viewpoint": [0.0, 1.0]},
              "viewpoint-inside": {"points": points, "viewpoint": points.mean(axis=0)},
              "millimetres": {"points": points * 1000, "normals": normals},
              "centimetres": {"points": points * 100},
              "crumb": {"points": points * 1e-2, "normals": normals}}[kind]
    np.savez(folder / f"{kind}.npz", **arrays)
    return folder / f"{kind}.npz"


@pytest.mark.parametrize("kind, message", [
    ("missing", "no such file"), ("suffix", "expected one of"), ("junk", "unreadable"), ("other", "no 'points'"),
    ("nan", "NaN or infinite"), ("zero", "zero length"), ("few", "5 points"), ("line", "on a line"),
    ("npy", r"not an NPZ archive \(a single .npy array, as numpy.save writes\); write one with numpy.savez"),
    ("nan-viewpoint", r"viewpoint \[nan, 0.0, 1.0\] is not finite"),
    ("viewpoint-shape", r"viewpoint must be 3 numbers \(x, y, z\), got shape \(2,\)"),
    ("viewpoint-inside", r"viewpoint \[.*\]: inside the cloud's extent"),
    ("millimetres", r"largest extent 1\d\d(\.\d+)? m is not that of a hand-held object \(0.01 to 0.5 m\); looks like "
                    r"millimetres: convert the file to metres \(coordinates x 0.001: 0.1\d+ m\); grasp --cloud reads "
                    r"metres, --scale is for meshes$"),
    ("centimetres", r"looks like centimetres: convert the file to metres \(coordinates x 0.01"),
    ("crumb", r"largest extent 0.001\d+ m is not that of a hand-held object \(0.01 to 0.5 m\)$"),
])
def test_bad_cloud_files_are_errors_naming_the_file(tmp_path, can, kind, message):
    path = bad_file(tmp_path, kind, can.points_O, can.normals_O)
    with pytest.raises(ValueError, match=message) as error:
        read_cloud_file(path)
    assert path.name in str(error.value)


def test_a_cloud_in_millimetres_given_as_arrays_is_refused(hand, can):
    with pytest.raises(ValueError, match=r"^scan: largest extent .* looks like millimetres: convert the points to "
                                         r"metres \(coordinates x 0.001"):
        grasps_from_cloud("palm-diffusion", can.points_O * 1000, can.normals_O, hand, 8, 2, seed=0, name="scan")


def test_downsampling_is_seeded_and_spreads_the_points():
    points = np.random.default_rng(0).uniform(-0.05, 0.05, (50_000, 3))
    first = downsample_index(points, 512, np.random.default_rng(3))
    assert np.array_equal(first, downsample_index(points, 512, np.random.default_rng(3)))
    assert not np.array_equal(first, downsample_index(points, 512, np.random.default_rng(4)))
    assert len(np.unique(first)) == 512
    kept = points[first]
    gaps = np.sort(np.linalg.norm(kept[:, None] - kept[None], axis=-1), axis=1)[:, 1]
    assert gaps.min() > 0.004  # farthest-point: no two kept points close together (random: about 0.1 mm)
    assert np.array_equal(downsample_index(points[:100], 512, np.random.default_rng(3)), np.arange(100))


def test_a_large_cloud_is_downsampled_and_the_command_says_so(tmp_path, capsys):
    """200,000 points without normals: thinned, normals estimated toward the viewpoint, sampled
    to MAX_POINTS, and the command's output and grasps.json say so."""
    can = trimesh.creation.capsule(height=0.08, radius=0.033, count=[16, 16])
    points = trimesh.sample.sample_surface(can, 200_000, seed=0)[0] + [0.0, 0.0, 0.5]
    viewpoint = np.array([0.0, 0.0, 1.0])
    np.savez(tmp_path / "big.npz", points=points, viewpoint=viewpoint)
    cloud = load_cloud_file(tmp_path / "big.npz", seed=2)
    assert cloud.points.shape == cloud.normals.shape == (MAX_POINTS, 3) and cloud.file_points == 200_000
    assert cloud.downsampled == f"200000 points downsampled to {MAX_POINTS} (farthest-point sampling of a random " \
                                f"{4 * MAX_POINTS} of them, seed 2)"
    assert np.all(np.sum(cloud.normals * (viewpoint - cloud.points), axis=1) >= 0)
    assert np.array_equal(cloud.points, load_cloud_file(tmp_path / "big.npz", seed=2).points)
    assert main(["grasp", "--cloud", str(tmp_path / "big.npz"), "--grasps", "2", "--candidates", "8",
                 "--out", str(tmp_path / "out")]) == 0
    assert f"200000 points downsampled to {MAX_POINTS}" in capsys.readouterr().out
    written = json.loads((tmp_path / "out" / "grasps.json").read_text())
    assert (written["points"], written["file_points"]) == (MAX_POINTS, 200_000) and "seed 0" in written["downsampled"]
    assert written["viewpoint"] == viewpoint.tolist() and len(cloud.views) == 1


def test_a_flat_view_is_planned_from_with_the_hand_on_the_cameras_side(hand):
    """A box's face seen face-on from 0.5 m above: a plane, planned from, not refused; the free
    space behind the face keeps every hand's palm in front of it."""
    xy = np.random.default_rng(0).uniform([-0.04, -0.025], [0.04, 0.025], size=(1024, 2))
    points, normals = np.column_stack([xy, np.zeros(1024)]), np.tile([0.0, 0.0, 1.0], (1024, 1))
    views = (DepthView.from_cloud(points, np.array([0.0, 0.0, 0.5])),)
    ranked = grasps_from_cloud("palm-diffusion", points, normals, hand, 32, 4, seed=0, name="box face", views=views)
    assert ranked.q.shape == (4, 29) and np.all(np.isfinite(ranked.q))
    assert np.all(ranked.q[:, 2] > 0.0)


def test_cli_grasp_cloud_writes_grasps_in_the_files_frame(tmp_path, can, capsys):
    cloud = write_ply(tmp_path / "can.ply", can.points_O + [0.0, 0.0, 0.5], can.normals_O)
    assert main(["grasp", "--cloud", str(cloud), "--grasps", "3", "--candidates", "16", "--out",
                 str(tmp_path / "out")]) == 0
    assert "no viewpoint, so the space behind the cloud counts as free" in capsys.readouterr().out
    written = json.loads((tmp_path / "out" / "grasps.json").read_text())
    assert written["simulated"] is False and len(written["grasps"]) == 3 and written["viewpoint"] is None
    assert np.allclose(written["p_FK"], can.points_O.mean(axis=0) + [0.0, 0.0, 0.5], atol=1e-6)
    assert (written["file_points"], written["downsampled"]) == (len(can.points_O), None)
    X_FH = np.array(written["grasps"][0]["X_FH"])
    assert np.allclose(X_FH[:3, 3], written["grasps"][0]["q"][:3])
    assert main(["grasp", "--cloud", str(cloud), "--method", "heuristic", "--out", str(tmp_path / "no")]) == 2
    assert "'heuristic' needs the object's model" in capsys.readouterr().err


def test_the_verifier_in_the_cloud_frame_is_the_objects_shifted(hand, can, power_grasp):
    verifier = GraspVerifier(hand, can, load_station_config())
    p_FK = np.array([0.01, -0.02, 0.015])
    in_K = VerifierInCloudFrame(verifier, p_FK)
    q_K = power_grasp.copy()
    q_K[:3] -= p_FK
    assert in_K.penetration(q_K[None]) == pytest.approx(verifier.penetration(power_grasp[None]))
    verified = in_K.settle_close(q_K)
    np.testing.assert_allclose(verified.q, q_K)
    assert verified.theta.shape == (20,)
    assert in_K.counts["settle_close"] == 1


def test_a_method_that_closes_the_hand_plans_from_a_cloud_given_a_hand(hand, can):
    """tactile-refined-k1 from one side of the can (K a few cm from O): the simulated hand closes
    once; without a hand it needs the object's model."""
    side = can.points_O[:, 0] > -0.01
    points, normals = can.points_O[side], can.normals_O[side]
    verifier = GraspVerifier(hand, can, load_station_config())
    ranked = grasps_from_cloud("tactile-refined-k1", points, normals, hand, 8, 2, seed=0, name="can side",
                               verifier=verifier)
    assert ranked.q.shape == (2, 29) and verifier.counts["settle_close"] == 1
    with pytest.raises(ValueError, match="'tactile-refined-k1' needs the object's model"):
        grasps_from_cloud("tactile-refined-k1", points, normals, hand, 8, 2, seed=0, name="can side")
