import numpy as np
import pytest
import trimesh

from object_models import ycb
from object_models.geometry import edge_defects


def test_every_ycb_mesh_has_a_category():
    names = ycb.names()
    assert len(names) == 78
    assert set(ycb.categories()) == set(names)


@pytest.mark.parametrize(("name", "length"),
                         [("011_banana", 0.19), ("002_master_chef_can", 0.14), ("058_golf_ball", 0.043)])
def test_scans_are_in_metres(name, length):
    assert ycb.load_scan(name).extents.max() == pytest.approx(length, rel=0.1)


def test_repair_closes_a_scan_with_sliver_faces():
    scan = ycb.load_scan("005_tomato_soup_can")
    assert not scan.is_watertight
    mesh = ycb.repair(scan)
    assert edge_defects(mesh) == (0, 0) and mesh.volume > 0


def test_small_object_processes_end_to_end(library):
    asset = library.load("ycb/014_lemon")
    assert asset.category == "fruit" and asset.provenance["mesh"] == "repaired"
    assert asset.trimesh().is_watertight and len(asset.convex_piece_paths) >= 1
    assert 0.02 <= asset.mass <= 0.5
    np.testing.assert_allclose(asset.trimesh().center_mass, 0.0, atol=1e-7)


def test_unrepairable_scan_falls_back_to_the_union_of_coacd_pieces(monkeypatch):
    box = trimesh.creation.box(extents=[0.05, 0.05, 0.05])
    edge = [i for i, v in enumerate(box.vertices) if v[0] > 0 and v[1] > 0]
    with_fin = trimesh.Trimesh(  # a zero-volume flap on one edge: left with open edges by repair
        np.vstack([box.vertices, [[0.05, 0.05, 0.0]]]), np.vstack([box.faces, [[*edge, 8]]]), process=False
    )
    monkeypatch.setattr(ycb, "load_scan", lambda name: with_fin)
    raw = ycb.build("fake_flap")
    assert raw.provenance["mesh"] == "coacd_union"
    assert edge_defects(raw.mesh) == (0, 0) and raw.mesh.volume > 0
