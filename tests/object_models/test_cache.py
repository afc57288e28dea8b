import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from object_models import DEFAULT_OBJECT_ID, ObjectLibrary, procedural
from object_models.cache import MANIFEST_FILE
from object_models.processing import PROCESSING_VERSION, SDF_FILE

HASH = procedural.source_hash(DEFAULT_OBJECT_ID.split("/")[1])


def test_cache_layout_and_manifest(library, tmp_path):
    asset = library.load(DEFAULT_OBJECT_ID)
    entry = tmp_path / "cache" / "objects" / f"v{PROCESSING_VERSION}" / "procedural" / "can_00"
    assert asset.mesh_path.parent == entry
    manifest = json.loads((entry / MANIFEST_FILE).read_text())
    assert manifest["processing_version"] == PROCESSING_VERSION
    assert set(manifest["files"]) >= {"mesh.obj", SDF_FILE, "pieces/piece_000.obj"}
    assert [p.name for p in entry.parent.iterdir()] == ["can_00"]  # no temporary folder left


def test_corrupt_entry_is_detected_and_rebuilt(library):
    asset = library.load(DEFAULT_OBJECT_ID)
    entry = asset.mesh_path.parent
    contents = {name: (entry / name).read_bytes() for name in json.loads((entry / MANIFEST_FILE).read_text())["files"]}
    sdf_values, points = np.array(asset.sdf.values), np.array(asset.points_O)
    (entry / SDF_FILE).write_bytes(b"garbage")
    assert "corrupt" in library.cache.problem(DEFAULT_OBJECT_ID, HASH)
    rebuilt = library.load(DEFAULT_OBJECT_ID)
    assert library.cache.problem(DEFAULT_OBJECT_ID, HASH) is None
    # The rebuilt entry is the same object, file for file, not just arrays of the same shape.
    assert {name: (entry / name).read_bytes() for name in contents} == contents
    np.testing.assert_array_equal(rebuilt.sdf.values, sdf_values)
    np.testing.assert_array_equal(rebuilt.points_O, points)


def test_unreadable_manifest_and_stale_source_are_rebuilt(library):
    entry = library.load(DEFAULT_OBJECT_ID).mesh_path.parent
    (entry / MANIFEST_FILE).write_text("{not json")
    assert "corrupt" in library.cache.problem(DEFAULT_OBJECT_ID, HASH)
    library.load(DEFAULT_OBJECT_ID)
    assert library.cache.problem(DEFAULT_OBJECT_ID, "another hash").startswith("stale")
    assert library.cache.problem(DEFAULT_OBJECT_ID, HASH) is None


def test_failed_build_leaves_no_entry(library):
    def fail(folder):
        (folder / "half.obj").write_text("v 0 0 0\n")
        raise RuntimeError("crash mid-build")

    with pytest.raises(RuntimeError):
        library.cache.get_or_build("procedural/box_00", "h", fail)
    assert list(library.cache.entry_dir("procedural/box_00").parent.iterdir()) == []


def test_concurrent_workers_build_one_entry(library):
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        volumes = list(pool.map(_load_volume, ["procedural/sphere_01"] * 2))
    assert volumes[0] == volumes[1]
    entry = library.cache.entry_dir("procedural/sphere_01")
    assert [p.name for p in entry.parent.iterdir()] == ["sphere_01"]
    assert library.cache.problem("procedural/sphere_01", procedural.source_hash("sphere_01")) is None


def test_prepare_records_failures_and_goes_on(library):
    failures = library.prepare(["random_urdfs/168", DEFAULT_OBJECT_ID])
    assert list(failures) == ["random_urdfs/168"] and "NaN" in failures["random_urdfs/168"]
    assert library.cache.problem(DEFAULT_OBJECT_ID, procedural.source_hash("can_00")) is None


def _load_volume(object_id):
    return ObjectLibrary.default().load(object_id).trimesh().volume
