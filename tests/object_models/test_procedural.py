import numpy as np
import pytest

from object_models import procedural
from object_models.geometry import edge_defects, union

FAMILIES = sorted(procedural.FAMILIES)


def test_at_least_fourteen_families():
    assert len(FAMILIES) >= 14


@pytest.mark.parametrize("family", FAMILIES)
def test_family_builds_a_watertight_hand_sized_union_of_convex_pieces(family):
    for k in (0, 7):
        raw = procedural.build(f"{family}_{k:02d}")
        assert edge_defects(raw.mesh) == (0, 0) and raw.mesh.is_winding_consistent
        assert raw.mesh.volume > 0
        extents = np.sort(raw.mesh.extents)
        assert 0.04 <= extents[2] <= 0.20 and extents[0] <= 0.09
        for piece in raw.convex_pieces:
            assert piece.is_watertight
            assert piece.volume == pytest.approx(piece.convex_hull.volume, rel=1e-6)
        assert union(raw.convex_pieces).volume == pytest.approx(raw.mesh.volume, rel=1e-6)


@pytest.mark.parametrize("family", FAMILIES)
def test_family_is_deterministic_per_seed(family):
    a, b = procedural.build(f"{family}_03"), procedural.build(f"{family}_03")
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    assert procedural.parameters(f"{family}_03") != procedural.parameters(f"{family}_04")
    assert procedural.source_hash(f"{family}_03") == procedural.source_hash(f"{family}_03")


def test_instance_zero_is_nominal():
    assert procedural.parameters("can_00") == {"radius": 0.0325, "height": 0.11}
