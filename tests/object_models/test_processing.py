import numpy as np
import pytest
import trimesh

from object_models import DEFAULT_OBJECT_ID, ObjectError, SdfGrid
from object_models.processing import DENSITY, MASS_MAX, MASS_MIN, clamped_mass, validate_mesh
from object_models.sdf import signed_distance


def test_mass_is_density_times_volume_clamped():
    assert clamped_mass(1e-4) == pytest.approx(DENSITY * 1e-4)
    assert clamped_mass(1e-6) == MASS_MIN
    assert clamped_mass(1e-2) == MASS_MAX


def test_default_object_asset(library):
    asset = library.load(DEFAULT_OBJECT_ID)
    mesh = asset.trimesh()
    assert mesh.is_watertight
    np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-7)
    assert np.sort(mesh.extents) == pytest.approx([0.065, 0.065, 0.11], abs=1e-3)
    # Unclamped mass: the inertia is trimesh's for the protocol's density.
    assert asset.mass == pytest.approx(DENSITY * mesh.volume)
    mesh.density = DENSITY
    np.testing.assert_allclose(asset.I_OOo_O, mesh.moment_inertia, rtol=1e-6, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(asset.I_OOo_O) > 0)
    assert asset.points_O.shape == asset.normals_O.shape == (1024, 3)
    np.testing.assert_allclose(np.linalg.norm(asset.normals_O, axis=1), 1.0, rtol=1e-6)
    assert np.all(asset.sdf.query(asset.points_O + 2e-3 * asset.normals_O) > 0)
    pieces = [trimesh.load_mesh(p, process=False) for p in asset.convex_piece_paths]
    assert sum(p.volume for p in pieces) == pytest.approx(mesh.volume, rel=1e-6)


@pytest.mark.parametrize("object_id", ["procedural/mug_01", "procedural/bowl_02", "random_urdfs/000"])
def test_normals_point_outward_and_sdf_is_accurate(library, object_id):
    asset = library.load(object_id)
    mesh = asset.trimesh()
    np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-7)
    assert np.all(signed_distance(mesh, asset.points_O + 1e-4 * asset.normals_O) > 0)
    assert np.all(signed_distance(mesh, asset.points_O - 1e-5 * asset.normals_O) < 0)
    rng = np.random.default_rng(0)
    p_OQ = asset.points_O[rng.integers(1024, size=3000)] + rng.uniform(-0.01, 0.01, (3000, 3))
    exact = signed_distance(mesh, p_OQ)
    near = np.abs(exact) < 0.01
    assert np.abs(asset.sdf.query(p_OQ) - exact)[near].max() < 1.5e-3


def test_sdf_grid_on_a_sphere_matches_the_analytic_distance():
    radius = 0.03
    grid = SdfGrid.from_mesh(trimesh.creation.icosphere(subdivisions=5, radius=radius))
    rng = np.random.default_rng(1)
    direction = rng.normal(size=(5000, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    p_OQ = direction * rng.uniform(radius - 0.01, radius + 0.01, (5000, 1))
    analytic = np.linalg.norm(p_OQ, axis=1) - radius
    assert np.abs(grid.query(p_OQ) - analytic).max() < 1e-3
    assert np.all(np.sign(grid.query(p_OQ[np.abs(analytic) > 1e-3])) == np.sign(analytic[np.abs(analytic) > 1e-3]))
    # Outside the grid: positive and never more than the true distance.
    far = direction[:100] * 0.2
    assert np.all((grid.query(far) > 0.1) & (grid.query(far) <= np.linalg.norm(far, axis=1) - radius + 1e-3))


def test_non_watertight_mesh_is_an_error_naming_object_and_open_edges():
    box = trimesh.creation.box()
    box.update_faces(np.arange(len(box.faces)) != 0)
    with pytest.raises(ObjectError, match=r"object 'test/open_box': mesh is not watertight \(3 open edges"):
        validate_mesh("test/open_box", box)


def test_non_finite_vertices_are_an_error():
    box = trimesh.creation.box()
    box.vertices[0] = np.nan
    with pytest.raises(ObjectError, match="'test/nan_box'.*non-finite"):
        validate_mesh("test/nan_box", box)
