"""`object_models.repair`: the smallest repair of a user's mesh that is watertight near the file."""

import numpy as np
import pytest
import trimesh
from scipy.spatial import Delaunay

from object_models import ObjectError, ycb
from object_models.cache import AssetCache
from object_models.geometry import edge_defects
from object_models.repair import DISTANCE_BOUND, repair_user_mesh, surface_distance
from object_models.user_mesh import load_user_mesh


def cup() -> trimesh.Trimesh:
    """A closed cup 8 cm across and 10 cm tall, walls 5 mm thick."""
    outer = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=24)
    inner = trimesh.creation.cylinder(radius=0.035, height=0.1, sections=24)
    inner.apply_translation([0, 0, 0.005])
    return trimesh.boolean.difference([outer, inner], engine="manifold")


def cup_with_a_small_hole(radius: float = 3e-4) -> trimesh.Trimesh:
    """The cup with a hexagonal hole of ``radius`` (m) in one wall triangle, 6 open edges: a hole
    that trimesh's fill_holes (3 and 4 edges only) leaves open. The triangle is cut into a fan
    around its centre (a Delaunay triangulation of its corners, the hexagon and the centre) and
    the fan's 6 triangles at the centre are left out."""
    mesh = cup()
    wall = int(np.flatnonzero(np.abs(mesh.face_normals[:, 2]) < 0.1)[0])
    a, b, c = mesh.vertices[mesh.faces[wall]]
    u = (b - a) / np.linalg.norm(b - a)
    v = np.cross(mesh.face_normals[wall], u)
    centre = (a + b + c) / 3
    angles = np.arange(6) * np.pi / 3
    hexagon = centre + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
    points = np.vstack([[a, b, c], hexagon, [centre]])
    triangles = Delaunay(np.column_stack([(points - a) @ u, (points - a) @ v])).simplices
    triangles = triangles[~np.any(triangles == 9, axis=1)]  # the fan at the centre left out
    triangles = np.where(np.cross(points[triangles[:, 1]] - points[triangles[:, 0]],
                                  points[triangles[:, 2]] - points[triangles[:, 0]]) @ mesh.face_normals[wall] < 0,
                         triangles[:, [0, 2, 1]].T, triangles.T).T  # wound as the wall
    corners = {0: mesh.faces[wall][0], 1: mesh.faces[wall][1], 2: mesh.faces[wall][2]}
    index = np.array([corners.get(i, len(mesh.vertices) + i - 3) for i in range(10)])
    faces = np.vstack([np.delete(mesh.faces, wall, axis=0), index[triangles]])
    return trimesh.Trimesh(np.vstack([mesh.vertices, points[3:]]), faces)


def test_a_cup_with_a_small_hole_is_filled_within_the_bound_and_the_repair_recorded():
    holed = cup_with_a_small_hole()
    open_edges, _ = edge_defects(holed)
    assert open_edges == 6
    assert edge_defects(ycb.repair(holed))[0] > 0, "the scan repair alone leaves it open (the case of issue 31)"
    repaired, record = repair_user_mesh("user/cup", holed)
    assert record.method == "fill holes" and repaired.is_watertight and repaired.is_winding_consistent
    assert record.open_edges == open_edges and record.bound_m == pytest.approx(DISTANCE_BOUND * 0.1)
    assert record.distance_m <= record.bound_m
    assert repaired.volume == pytest.approx(cup().volume, rel=0.01)


def test_vertices_split_along_texture_seams_are_merged():
    """An OBJ's corners split by their texture coordinates share no vertex: 12 loose triangles."""
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    corners = box.vertices[box.faces].reshape(-1, 3)
    uv = np.random.default_rng(0).random((len(corners), 2))
    split = trimesh.Trimesh(corners, np.arange(len(corners)).reshape(-1, 3), process=False,
                            visual=trimesh.visual.TextureVisuals(uv=uv))
    split.merge_vertices()  # what loading does: vertices of other texture coordinates are not merged
    assert edge_defects(split) == (36, 0)
    repaired, record = repair_user_mesh("user/box", split)
    assert record.method == "merge seams" and record.distance_m < 1e-9
    assert repaired.volume == pytest.approx(0.05 ** 3)


def test_a_mesh_the_scan_repair_accepts_is_repaired_exactly_as_before():
    """The scan repair (`ycb.repair`, the library's) comes first: what it accepted is unchanged."""
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    lidless = trimesh.Trimesh(box.vertices, box.faces[box.face_normals[:, 2] < 0.5])
    repaired, record = repair_user_mesh("user/box", lidless)
    before = ycb.repair(lidless)
    assert record.method == "scan repair"
    assert np.array_equal(repaired.vertices, before.vertices) and np.array_equal(repaired.faces, before.faces)


def test_a_tube_whose_fill_would_move_the_surface_past_the_bound_is_refused():
    """A cup with no bottom and no lid: closing it would put a surface 3 cm from any of the file."""
    cylinder = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=24)
    tube = trimesh.Trimesh(cylinder.vertices, cylinder.faces[np.abs(cylinder.face_normals[:, 2]) < 0.5])
    with pytest.raises(ObjectError) as error:
        repair_user_mesh("user/tube", tube)
    message = str(error.value)
    assert message.startswith("object 'user/tube': mesh is not watertight (48 open edges, 0 non-manifold edges) "
                              "and no repair gives a watertight mesh within 1 mm (1% of its largest extent) of it: ")
    assert "fill holes: " in message and "mm from the file" in message


def test_surface_distance_is_the_larger_one_sided_distance():
    small = trimesh.creation.box([0.1, 0.1, 0.1])
    large = trimesh.creation.box([0.102, 0.102, 0.102])
    assert surface_distance(small, large) == pytest.approx(0.001 * np.sqrt(3), abs=1e-6)  # a corner to a corner
    assert surface_distance(small, small) == pytest.approx(0.0, abs=1e-9)


def test_a_user_mesh_records_and_prints_its_repair(tmp_path, capsys):
    cup_with_a_small_hole().export(tmp_path / "cup.stl")
    asset = load_user_mesh(tmp_path / "cup.stl", cache=AssetCache(tmp_path / "cache"))
    repair = asset.provenance["repair"]
    assert repair["method"] == "fill holes" and 0 <= repair["distance_m"] <= repair["bound_m"]
    assert "'cup.stl': repair 'fill holes' (" in capsys.readouterr().err
