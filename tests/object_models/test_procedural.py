import json
import os
import subprocess
import sys
import zlib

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


@pytest.fixture(scope="module")
def hashes_in_another_process():
    """Every instance-03 and -04 source hash, computed in a fresh interpreter with another hash seed."""
    script = ("import json; from object_models import procedural; print(json.dumps({n: procedural.source_hash(n) "
              f"for f in {FAMILIES!r} for n in (f + '_03', f + '_04')}}))")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                            env={**os.environ, "PYTHONHASHSEED": "12345"})
    return json.loads(result.stdout)


@pytest.mark.parametrize("family", FAMILIES)
def test_family_is_deterministic_per_seed(family, hashes_in_another_process):
    name = f"{family}_03"
    # The parameters follow the documented rule: uniform in each range from default_rng([crc32(family), k]).
    rng = np.random.default_rng([zlib.crc32(family.encode()), 3])
    for key, (low, high) in procedural.FAMILIES[family][1].items():
        value = rng.uniform(low, high)
        assert procedural.parameters(name)[key] == (round(value) if isinstance(low, int) else value)
    a = procedural.build(name)
    np.random.seed(7)  # library code must not depend on numpy's global generator
    np.random.uniform(size=100)
    b = procedural.build(name)
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    np.testing.assert_array_equal(a.mesh.faces, b.mesh.faces)
    assert procedural.parameters(name) != procedural.parameters(f"{family}_04")
    # The cache key is stable across processes and tells instances apart.
    assert procedural.source_hash(name) == hashes_in_another_process[name]
    assert procedural.source_hash(name) != procedural.source_hash(f"{family}_04")
    assert hashes_in_another_process[f"{family}_04"] == procedural.source_hash(f"{family}_04")


def test_instance_zero_is_nominal():
    assert procedural.parameters("can_00") == {"radius": 0.0325, "height": 0.11}
