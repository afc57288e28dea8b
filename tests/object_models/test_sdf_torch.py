"""object_models/sdf_torch.py: grid_sample queries equal SdfGrid.query (inside and outside
the grid), per-environment batches, normals on a sphere, and a missing grid."""

import numpy as np
import pytest
import torch
import trimesh

from object_models.sdf import SdfGrid
from object_models.sdf_torch import TorchSdf, TorchSdfBatch

RADIUS = 0.03


@pytest.fixture(scope="module")
def sphere() -> SdfGrid:
    return SdfGrid.from_mesh(trimesh.creation.icosphere(subdivisions=3, radius=RADIUS))


@pytest.fixture(scope="module")
def box() -> SdfGrid:
    """Not a cube, and shifted: every axis has its own extent and origin."""
    mesh = trimesh.creation.box(extents=(0.04, 0.02, 0.06))
    mesh.apply_translation((0.01, -0.02, 0.005))
    return SdfGrid.from_mesh(mesh)


def _points(rng, shape):
    """Points in and around both grids, many outside them (the out-of-grid rule)."""
    return rng.uniform(-0.09, 0.09, shape + (3,))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_query_equals_numpy(sphere, box, dtype):
    rng = np.random.default_rng(0)
    p_OQ = _points(rng, (3, 400))
    for grid in (sphere, box):
        phi = TorchSdf.from_grid(grid, dtype=dtype).query(torch.tensor(p_OQ, dtype=dtype))
        assert phi.shape == (3, 400) and phi.dtype == dtype
        np.testing.assert_allclose(phi.numpy(), grid.query(p_OQ.reshape(-1, 3)).reshape(3, 400), atol=1e-5, rtol=0)


def test_axis_order_on_an_asymmetric_grid(box):
    """Grid points themselves: any axis mix-up between (i, j, k) and grid_sample's (W, H, D) shows."""
    nx, ny, nz = box.values.shape
    index = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1).reshape(-1, 3)
    p_OQ = box.p_OGo + box.spacing * index
    phi = TorchSdf.from_grid(box, dtype=torch.float64).query(torch.tensor(p_OQ)[None])[0]
    np.testing.assert_allclose(phi.numpy(), box.values.reshape(-1), atol=1e-7)


def test_batch_of_grids_answers_each_environment_with_its_own(sphere, box):
    rng = np.random.default_rng(1)
    p_OQ = _points(rng, (2, 300))
    batch = TorchSdfBatch.from_grids([sphere, box], names=["sphere", "box"])
    phi = batch.query(torch.tensor(p_OQ, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(phi[0], sphere.query(p_OQ[0]), atol=1e-5, rtol=0)
    np.testing.assert_allclose(phi[1], box.query(p_OQ[1]), atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match="a batch of 3 point sets for 2 SDF grids"):
        batch.query(torch.zeros(3, 5, 3))
    with pytest.raises(ValueError, match=r"p_OQ: expected shape \(B, N, 3\)"):
        batch.query(torch.zeros(5, 3))


def test_normal_matches_the_sphere(sphere):
    rng = np.random.default_rng(2)
    direction = rng.normal(size=(1, 500, 3))
    direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
    p_OQ = direction * rng.uniform(RADIUS - 0.01, RADIUS + 0.01, (1, 500, 1))
    sdf = TorchSdf.from_grid(sphere, dtype=torch.float64)
    n_O = sdf.normal(torch.tensor(p_OQ)).numpy()
    np.testing.assert_allclose(np.linalg.norm(n_O, axis=-1), 1.0, atol=1e-12)
    assert np.degrees(np.arccos(np.clip((n_O * direction).sum(-1), -1, 1))).max() < 3.0
    phi, gradient = sdf.query_and_gradient(torch.tensor(p_OQ))
    np.testing.assert_allclose(phi.numpy(), sdf.query(torch.tensor(p_OQ)).numpy(), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(gradient.numpy(), axis=-1), 1.0, atol=0.05)  # |grad phi| = 1


def test_gradients_are_finite_inside_on_and_outside_the_grid(sphere):
    """Backpropagation through a query: points inside the object (value <= 0) and outside the grid."""
    p_OQ = torch.tensor([[[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [RADIUS, 0.0, 0.0], [0.5, 0.0, 0.0]]],
                        requires_grad=True)
    TorchSdf.from_grid(sphere).query(p_OQ).sum().backward()
    assert torch.isfinite(p_OQ.grad).all()
    np.testing.assert_allclose(p_OQ.grad[0, 1:, 0].numpy(), 1.0, atol=0.05)  # d phi / d x = 1 along +x


def test_object_without_a_grid_is_named():
    with pytest.raises(ValueError, match="object 'ycb/011_banana': has no SDF grid"):
        TorchSdf.from_grid(None, name="ycb/011_banana")
    with pytest.raises(ValueError, match="object 'b': has no SDF grid"):
        TorchSdfBatch.from_grids([SdfGrid(np.zeros(3), 0.01, np.ones((2, 2, 2), np.float32)), None], names=["a", "b"])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_equals_cpu(sphere):
    p_OQ = torch.tensor(_points(np.random.default_rng(3), (4, 200)), dtype=torch.float32)
    cpu = TorchSdf.from_grid(sphere).query_and_gradient(p_OQ)
    cuda = TorchSdf.from_grid(sphere, device="cuda").query_and_gradient(p_OQ.cuda())
    for a, b in zip(cpu, cuda):
        assert b.is_cuda
        np.testing.assert_allclose(b.cpu().numpy(), a.numpy(), atol=1e-5)


def test_grid_query_keeps_the_shape_of_its_points(asset_cache):
    from object_models import DEFAULT_OBJECT_ID, ObjectLibrary
    grid = ObjectLibrary.default().load(DEFAULT_OBJECT_ID).sdf
    p_OQ = np.random.default_rng(0).uniform(-0.1, 0.1, size=(2, 5, 3))
    phi = grid.query(p_OQ)
    assert phi.shape == (2, 5)
    np.testing.assert_array_equal(phi.reshape(-1), grid.query(p_OQ.reshape(-1, 3)))
    assert grid.query(np.zeros(3)).shape == ()
