import pytest
import torch

from learned.tactile.pretraining import (
    AugmentConfig,
    augment,
    force_alignment_loss,
    mask_links,
    masked_reconstruction_loss,
    simsiam_loss,
    wrench_r2,
)


def test_reconstruction_counts_the_hidden_taxels_only():
    predicted = torch.tensor([[1.0, 2.0, 3.0, 9.0]])
    target = torch.tensor([[0.0, 2.0, 5.0, 0.0]])
    hidden = torch.tensor([[True, True, True, False]])
    assert masked_reconstruction_loss(predicted, target, hidden).item() == pytest.approx((1 + 0 + 4) / 3)
    with pytest.raises(ValueError, match="no taxel is hidden"):
        masked_reconstruction_loss(predicted, target, torch.zeros_like(hidden))


def test_simsiam_is_minus_one_for_aligned_views_zero_for_orthogonal_and_stops_the_target_gradient():
    p1, z2 = torch.tensor([[1.0, 0.0]]), torch.tensor([[3.0, 0.0]])
    p2, z1 = torch.tensor([[0.0, 2.0]]), torch.tensor([[0.0, 1.0]])
    assert simsiam_loss(p1, z1, p2, z2).item() == pytest.approx(-1.0)
    assert simsiam_loss(p1, torch.tensor([[1.0, 0.0]]), p2, torch.tensor([[0.0, 1.0]])).item() == pytest.approx(0.0)
    p1, z1, p2, z2 = (torch.randn(4, 3, requires_grad=True) for _ in range(4))
    simsiam_loss(p1, z1, p2, z2).backward()
    assert p1.grad is not None and p2.grad is not None and z1.grad is None and z2.grad is None


def test_force_alignment_is_the_mean_squared_error_in_the_heads_units():
    predicted, target = torch.zeros(1, 16, 6), torch.ones(1, 16, 6)
    scale = torch.tensor([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    assert force_alignment_loss(predicted, target, scale).item() == pytest.approx((1.0 + 0.25) / 2)


def test_r2_is_one_for_the_truth_and_zero_for_the_mean():
    target = torch.randn(50, 16, 6)
    assert wrench_r2(target, target) == pytest.approx({"torque": 1.0, "force": 1.0, "all": 1.0})
    mean = target.reshape(-1, 6).mean(0).expand(50, 16, 6)
    assert wrench_r2(mean, target)["all"] == pytest.approx(0.0, abs=1e-9)


def test_mask_links_hides_round_ratio_links_per_row_and_at_least_one():
    generator = torch.Generator().manual_seed(0)
    masked = mask_links(100, 16, 0.3, generator)
    assert masked.shape == (100, 16) and bool((masked.sum(1) == 5).all())
    assert len({tuple(row.tolist()) for row in masked}) > 50  # different links on different rows
    assert bool((mask_links(10, 16, 0.0, generator).sum(1) == 1).all())


def test_augment_gain_noise_and_dead_taxels():
    pressure = torch.rand(8, 6) + 0.5
    taxel_link = torch.tensor([0, 0, 0, 1, 1, 1])
    generator = torch.Generator().manual_seed(0)
    doubled = augment(pressure, taxel_link, AugmentConfig(gain_range=(2.0, 2.0), noise=0.0, dead_fraction=0.0),
                      generator)
    torch.testing.assert_close(doubled, 2 * pressure)
    dead = augment(pressure, taxel_link, AugmentConfig(dead_fraction=1.0), generator)
    assert bool((dead == 0).all())
    view = augment(pressure, taxel_link, AugmentConfig(gain_range=(0.5, 1.5), noise=0.0, dead_fraction=0.0),
                   generator)
    ratio = view / pressure  # one gain per link and row, within its range
    assert torch.allclose(ratio[:, :3], ratio[:, :1].expand(8, 3)) and torch.allclose(ratio[:, 3:], ratio[:, 3:4])
    assert bool(((ratio >= 0.5 - 1e-6) & (ratio <= 1.5 + 1e-6)).all())
    assert bool((augment(torch.zeros(2, 6), taxel_link, AugmentConfig(), generator) == 0).all())
