import torch

from learned.points.ops import chamfer_l2, farthest_point_sample, gather_points, group, interpolate, knn


def test_fps_picks_spread_points():
    p = torch.linspace(0, 1, 11)[:, None].expand(-1, 3).contiguous()[None]
    index = farthest_point_sample(p, 3)
    assert sorted(index[0].tolist()) == [0, 5, 10]


def test_fps_batched_and_seeded():
    p = torch.rand(2, 100, 3, generator=torch.Generator().manual_seed(0))
    a = farthest_point_sample(p, 10, torch.Generator().manual_seed(1))
    b = farthest_point_sample(p, 10, torch.Generator().manual_seed(1))
    assert a.shape == (2, 10) and torch.equal(a, b)
    assert all(len(set(row.tolist())) == 10 for row in a)


def test_knn_matches_brute_force():
    g = torch.Generator().manual_seed(0)
    p, q = torch.rand(2, 50, 3, generator=g), torch.rand(2, 7, 3, generator=g)
    d2, index = knn(q, p, 4)
    brute = ((q[:, :, None] - p[:, None]) ** 2).sum(-1).sort(-1)
    assert torch.equal(index, brute.indices[..., :4])
    assert torch.allclose(d2, brute.values[..., :4], atol=1e-6)


def test_group_shapes_and_relative_coordinates():
    p = torch.rand(3, 200, 3, generator=torch.Generator().manual_seed(0))
    centres, groups = group(p, 16, 8)
    assert centres.shape == (3, 16, 3) and groups.shape == (3, 16, 8, 3)
    assert torch.allclose(groups[:, :, 0], torch.zeros(3, 16, 3), atol=1e-6)  # each centre is its own nearest


def test_interpolate_is_exact_at_the_centres():
    g = torch.Generator().manual_seed(0)
    p, f = torch.rand(2, 10, 3, generator=g), torch.rand(2, 10, 5, generator=g)
    assert torch.allclose(interpolate(p, p, f), f, atol=1e-4)
    assert torch.allclose(gather_points(f, torch.tensor([[1, 2], [3, 4]])), torch.stack([f[0, 1:3], f[1, 3:5]]))


def test_chamfer_zero_on_identical_sets():
    a = torch.rand(4, 6, 3)
    assert float(chamfer_l2(a, a[:, torch.randperm(6)])) < 1e-12
    assert float(chamfer_l2(a, a + 1.0)) > 0


def test_augmentations():
    import numpy as np

    from learned.points.augment import augment, random_rotation, resample, visible_points
    rng = np.random.default_rng(0)
    R = random_rotation(rng)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    n = rng.normal(size=(4000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    p = 0.05 * n  # a sphere of radius 5 cm
    # A flat plate 3 cm behind the sphere (seen from +z) is hidden where the sphere covers it.
    plate = np.c_[rng.uniform(-0.1, 0.1, size=(500, 2)), np.full(500, -0.08)]
    pts, nrm = np.r_[p, plate], np.r_[n, np.tile([0, 0, 1.0], (500, 1))]  # sphere denser than a pixel
    seen = visible_points(pts, nrm, np.array([0, 0, 1.0]))
    assert (nrm[seen] @ [0, 0, 1.0] > 0).all()
    hidden = np.arange(4000, 4500)[np.linalg.norm(plate[:, :2], axis=1) < 0.04]
    assert len(np.intersect1d(seen, hidden)) == 0
    assert len(np.intersect1d(seen, np.arange(4000, 4500))) > 300
    assert len(resample(np.arange(10), 50, rng)) == 50 and len(set(resample(np.arange(100), 50, rng))) == 50
    q, m, index = augment(p, n, rng, partial_probability=1.0)
    assert q.shape == (4000, 3) and np.allclose(np.linalg.norm(q, axis=1), 0.05) and len(np.unique(index)) < 2800
