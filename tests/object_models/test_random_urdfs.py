import numpy as np
import pytest

from object_models import ObjectError, random_urdfs
from object_models.geometry import edge_defects


def test_obj_groups_are_parsed_with_every_face_format(tmp_path):
    obj = tmp_path / "two.obj"
    obj.write_text(
        "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
        "f 1/1/1 2/1/1 3/1/1\nf 1//1 2//1 4//1\nf 1 3 4\nf 2/1 3/1 4/1\n"
        "o b\nv 5 5 5\nv 6 5 5\nv 5 6 5\nv 5 5 6\nf -4 -3 -2\nf -4 -3 -1\nf 5 7 8\nf 6 7 8\n"
    )
    a, b = random_urdfs.read_groups(obj)
    np.testing.assert_array_equal(a, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    np.testing.assert_array_equal(b, a + 5)


def test_nan_blob_is_skipped_with_a_reason():
    with pytest.raises(ObjectError, match=r"'random_urdfs/168'.*NaN"):
        random_urdfs.load_pieces("168")


def test_hand_size_rule():
    assert random_urdfs.hand_size_factor(np.array([0.03, 0.05, 0.1])) == 1.0
    assert random_urdfs.hand_size_factor(np.array([0.03, 0.05, 0.4])) == pytest.approx(0.5)
    assert random_urdfs.hand_size_factor(np.array([0.12, 0.15, 0.18])) == pytest.approx(0.75)
    assert random_urdfs.hand_size_factor(np.array([0.005, 0.01, 0.02])) == pytest.approx(2.0)


def test_blob_builds_watertight_at_hand_size():
    raw = random_urdfs.build("000")
    assert edge_defects(raw.mesh) == (0, 0) and raw.mesh.volume > 0
    assert len(raw.convex_pieces) == raw.provenance["num_groups"] == 5
    assert 0.04 <= raw.mesh.extents.max() <= 0.2 + 2e-3
    assert raw.provenance["urdf_scale"] == [0.015] * 3
