import json

import numpy as np
import pytest
import trimesh

from object_models import ObjectError
from object_models.cache import AssetCache
from object_models.user_mesh import SPLIT, UserMeshes, load_user_mesh, read_mesh


@pytest.fixture
def cache(tmp_path):
    return AssetCache(tmp_path / "cache")


def can_mesh() -> trimesh.Trimesh:
    """A capsule of a can's size: 6.6 cm across, 14.6 cm long."""
    return trimesh.creation.capsule(height=0.08, radius=0.033, count=[16, 16])


def test_a_mesh_file_becomes_a_user_asset_and_the_second_load_reads_the_cache(tmp_path, cache):
    can_mesh().export(tmp_path / "mug.stl")
    asset = load_user_mesh(tmp_path / "mug.stl", cache=cache)
    assert (asset.id, asset.source, asset.category, asset.split) == ("user/mug", "user", "user", SPLIT)
    assert SPLIT not in ("seen", "unseen")
    assert np.allclose(asset.trimesh().center_mass, 0, atol=1e-6)  # processed: the origin at the COM
    assert asset.points_O.shape == (1024, 3) and asset.convex_piece_paths
    assert asset.provenance["scale"] == 1.0
    entry = asset.mesh_path.parent
    built = (entry / "manifest.json").stat().st_mtime_ns
    again = load_user_mesh(tmp_path / "mug.stl", cache=cache)
    assert again.mesh_path == asset.mesh_path and (entry / "manifest.json").stat().st_mtime_ns == built
    assert np.array_equal(again.points_O, asset.points_O)


def test_the_cache_entry_is_keyed_by_the_content_and_the_scale(tmp_path, cache):
    can_mesh().apply_scale(1000).export(tmp_path / "can.stl")  # millimetres
    by_mm = load_user_mesh(tmp_path / "can.stl", scale=0.001, cache=cache)
    assert np.isclose(np.max(by_mm.trimesh().extents), 0.146, atol=1e-3)
    other = load_user_mesh(tmp_path / "can.stl", scale=0.0005, cache=cache)
    assert other.mesh_path.parent != by_mm.mesh_path.parent
    assert np.isclose(np.max(other.trimesh().extents), 0.073, atol=1e-3)
    trimesh.creation.box([0.05, 0.05, 0.1]).export(tmp_path / "can.stl")  # same name, other content
    box = load_user_mesh(tmp_path / "can.stl", scale=1.0, cache=cache)
    assert np.allclose(sorted(box.trimesh().extents), [0.05, 0.05, 0.1])
    manifest = json.loads((box.mesh_path.parent / "manifest.json").read_text())
    assert manifest["object_id"].startswith("user/can-")


def sheet() -> trimesh.Trimesh:
    return trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0.01]], [[0, 1, 2], [1, 3, 2]])


def can_with_nan_vertex() -> trimesh.Trimesh:
    """The can with one vertex at NaN: the 6 triangles around it (trimesh's processing drops them)."""
    can = can_mesh()
    vertices = can.vertices.copy()
    vertices[5] = np.nan
    return trimesh.Trimesh(vertices, can.faces, process=False)


@pytest.mark.parametrize("name, content, scale, message", [
    ("missing.stl", None, 1.0, "no such file"),
    ("notes.txt", "a note", 1.0, "suffix '.txt' is not one of .stl, .obj, .ply"),
    ("junk.ply", "hello world\n", 1.0, r"not a readable mesh \(ValueError"),
    ("empty.obj", "# no vertices, no faces\n", 1.0, "holds no triangles"),
    ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", 1.0, "holds no triangles"),
    ("sheet.stl", sheet, 1.0, r"mesh is not watertight \(4 open edges, 0 non-manifold edges\)"),
    ("can_mm.stl", lambda: can_mesh().apply_scale(1000), 1.0,
     r"largest extent 146 m at --scale 1 .*; looks like millimetres, pass --scale 0.001"),
    ("can_cm.stl", lambda: can_mesh().apply_scale(100), 1.0, "looks like centimetres, pass --scale 0.01"),
    ("crumb.stl", lambda: can_mesh().apply_scale(0.01), 1.0, r"largest extent 0.00146 m .* \(0.01 to 0.5 m\)$"),
    ("can_scaled.stl", can_mesh, 1000.0, r"at --scale 1000 .*; try --scale 1 \(0.146 m\)"),
    ("can.stl", can_mesh, -1.0, "--scale -1 must be a positive number"),
    ("nan.stl", can_with_nan_vertex, 1.0,  # an STL stores each triangle's corners: the NaN vertex 6 times
     r"6 of 1536 vertices have NaN or infinite coordinates \(6 of 512 triangles use them\)"),
    ("nan.obj", can_with_nan_vertex, 1.0, r"1 of 258 vertices have NaN or infinite coordinates \(6 of 512 triangles"),
], ids=["missing", "suffix", "unreadable", "empty", "no-faces", "not-watertight", "millimetres", "centimetres",
        "too-small", "scaled-too-far", "bad-scale", "nan-vertex-stl", "nan-vertex-obj"])
def test_a_bad_mesh_file_is_an_error_naming_the_file_and_the_defect(tmp_path, cache, name, content, scale, message):
    path = tmp_path / name
    if callable(content):
        content().export(path)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(ObjectError, match=message) as error:
        load_user_mesh(path, scale=scale, cache=cache)
    assert str(error.value).startswith(f"mesh file '{path}': ")
    assert not list((tmp_path / "cache").rglob("manifest.json")), "no cache entry for a bad file"


def test_an_open_box_is_repaired_as_library_scans_are(tmp_path):
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    top = box.face_normals[:, 2] > 0.5
    assert top.sum() == 2
    trimesh.Trimesh(box.vertices, box.faces[~top]).export(tmp_path / "open.stl")  # the lid missing
    assert not read_mesh(tmp_path / "open.stl").is_watertight
    asset = load_user_mesh(tmp_path / "open.stl", cache=AssetCache(tmp_path / "cache"))
    assert np.isclose(asset.trimesh().volume, 0.05 ** 3, rtol=1e-6)


def test_a_folder_names_its_meshes_by_path_and_refuses_two_files_of_one_id(tmp_path):
    (tmp_path / "cups" / "deep").mkdir(parents=True)
    can_mesh().export(tmp_path / "cups" / "deep" / "blue.stl")
    can_mesh().export(tmp_path / "ball.PLY")
    meshes = UserMeshes(tmp_path)
    assert meshes.ids() == ["user/ball", "user/cups/deep/blue"]
    assert [meshes.category(i) for i in meshes.ids()] == ["ball", "deep"]
    assert set(meshes.files) == {"ball.PLY", "cups/deep/blue.stl"}
    with pytest.raises(ObjectError, match="not a mesh file of --objects-dir"):
        meshes.load("user/cups/blue")
    can_mesh().export(tmp_path / "cups" / "deep" / "blue.obj")
    with pytest.raises(ObjectError, match=r"'cups/deep/blue.obj' and 'cups/deep/blue.stl' are both object "
                                          r"'user/cups/deep/blue'"):
        UserMeshes(tmp_path)


def test_a_millimetre_file_in_a_folder_gets_a_hint_it_can_follow_there(tmp_path):
    """`eval --objects-dir` has no --scale: the hint says to convert the file or grasp it alone."""
    can_mesh().apply_scale(1000).export(tmp_path / "can_mm.stl")
    with pytest.raises(ObjectError) as error:
        UserMeshes(tmp_path).load("user/can_mm")
    message = str(error.value)
    assert message.startswith(f"mesh file '{tmp_path / 'can_mm.stl'}': largest extent 146 m is not that of a "
                              f"hand-held object (0.01 to 0.5 m); looks like millimetres: convert the file to metres "
                              f"(coordinates x 0.001: 0.146 m); --objects-dir reads metres, or grasp the file alone")
    assert message.endswith(f"palmgrasp grasp --mesh '{tmp_path / 'can_mm.stl'}' --scale 0.001")
    assert "pass --scale" not in message and "at --scale" not in message
