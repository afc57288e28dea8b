"""The processed SDF grid agrees with the exact mesh distance within 1 mm for points within
1 cm of the surface (issue 3), on objects with sharp edges, thin walls and a YCB scan."""

import numpy as np
import pytest
import trimesh

from object_models import ObjectLibrary
from object_models.sdf import SDF_EXACT_BAND, SDF_SPACING, signed_distance

OBJECT_IDS = ["procedural/can_00", "procedural/mug_01", "procedural/box_00", "random_urdfs/000", "ycb/014_lemon"]
TOLERANCE = 1e-3  # m
NUM_SAMPLES = 60000


@pytest.fixture(scope="module")
def library() -> ObjectLibrary:
    """The default library in the session's temporary cache (tests/conftest.py)."""
    return ObjectLibrary.default()


@pytest.mark.parametrize("object_id", OBJECT_IDS)
def test_grid_is_within_a_millimetre_of_the_exact_distance_near_the_surface(library, object_id):
    asset = library.load(object_id)
    mesh = asset.trimesh()
    grid = asset.sdf
    assert grid.spacing == pytest.approx(SDF_SPACING, rel=0.05)
    assert grid.values.dtype == np.float32 and grid.values.nbytes <= 8 * 2**20

    rng = np.random.default_rng(3)
    points, _ = trimesh.sample.sample_surface(mesh, NUM_SAMPLES, seed=3)
    p_OQ = points + rng.uniform(-SDF_EXACT_BAND, SDF_EXACT_BAND, points.shape)
    exact = signed_distance(mesh, p_OQ)
    near = np.abs(exact) <= SDF_EXACT_BAND
    assert near.mean() > 0.5
    error = np.abs(grid.query(p_OQ[near]) - exact[near])
    assert error.max() <= TOLERANCE, f"{object_id}: max error {error.max() * 1e3:.3f} mm"
    # On the surface itself, in particular, the grid reads (nearly) zero.
    assert np.abs(grid.query(points)).max() <= TOLERANCE

    # Farther from the surface the nodes hold the values of a grid of twice the spacing, each
    # within a cell diagonal of the truth: a query anywhere in the box is within two.
    top = grid.p_OGo + grid.spacing * (np.array(grid.values.shape) - 1)
    p_OB = rng.uniform(grid.p_OGo, top, (5000, 3))
    far_error = np.abs(grid.query(p_OB) - signed_distance(mesh, p_OB))
    assert far_error.max() <= 2 * np.sqrt(3) * grid.spacing
