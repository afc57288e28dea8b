"""The progress bar of `load_user_mesh`: its stages while a mesh file is processed, nothing when it is cached."""

import trimesh

from object_models.cache import AssetCache
from object_models.user_mesh import UserMeshes, load_user_mesh


def test_processing_shows_its_stages_once_and_a_cached_load_shows_nothing(tmp_path, capsys):
    trimesh.creation.capsule(height=0.08, radius=0.033, count=[16, 16]).export(tmp_path / "mug.stl")
    cache = AssetCache(tmp_path / "cache")
    built = load_user_mesh(tmp_path / "mug.stl", cache=cache)
    bar = capsys.readouterr().err
    assert "processing 'mug.stl'" in bar and "2/2" in bar
    assert all(stage in bar for stage in ("convex pieces", "SDF grid, point cloud, files"))
    again = load_user_mesh(tmp_path / "mug.stl", cache=cache)
    assert capsys.readouterr().err == ""
    assert again.mesh_path == built.mesh_path


def test_a_folder_of_meshes_loads_without_a_bar_per_file(tmp_path, capsys, monkeypatch):
    """A run over --objects-dir has its own bar over the objects."""
    monkeypatch.setenv("PALMGRASP_CACHE", str(tmp_path / "cache"))
    trimesh.creation.box([0.05, 0.05, 0.1]).export(tmp_path / "box.stl")
    meshes = UserMeshes(tmp_path)
    meshes.load("user/box")
    assert capsys.readouterr().err == ""
