"""learned/training/optim.py: the one optimiser of every trainer."""

import pytest
import torch

from learned.training.optim import OptimConfig, cosine_lr, make_optimizer, optimizer_step


def test_the_schedule_warms_up_linearly_then_decays_to_zero():
    assert [cosine_lr(1.0, s, 10, 2) for s in (0, 1)] == [0.5, 1.0]
    assert cosine_lr(1.0, 2, 10, 2) == pytest.approx(1.0) and cosine_lr(1.0, 10, 10, 2) == pytest.approx(0.0)
    assert cosine_lr(1.0, 6, 10, 2) == pytest.approx(0.5)


def test_groups_keep_their_own_peak_and_steps_follow_the_schedule():
    a, b = torch.nn.Parameter(torch.ones(2)), torch.nn.Parameter(torch.ones(3))
    optim = OptimConfig(lr=0.1, weight_decay=0.0, warmup_steps=0, grad_clip=1e9)
    opt = make_optimizer([{"params": [a], "lr": 0.05}, {"params": [b]}], optim)
    assert [g["base_lr"] for g in opt.param_groups] == [0.05, 0.1]

    def compute():
        loss = (a ** 2).sum() + (b ** 2).sum()
        loss.backward()
        return {"loss": loss.item()}

    terms = optimizer_step(opt, optim, 5, 10, compute)
    assert terms == {"loss": 5.0}
    assert [g["lr"] for g in opt.param_groups] == pytest.approx([0.025, 0.05])
    assert torch.all(a < 1.0) and torch.all(b < 1.0)


def test_gradients_are_clipped_to_the_configured_norm():
    w = torch.nn.Parameter(torch.zeros(4))
    optim = OptimConfig(lr=1.0, weight_decay=0.0, warmup_steps=0, grad_clip=0.5)
    opt = make_optimizer([w], optim)

    def compute():
        (w * torch.tensor([30.0, 40.0, 0.0, 0.0])).sum().backward()
        return {}

    optimizer_step(opt, optim, 0, 1, compute)
    assert torch.linalg.vector_norm(w.grad) == pytest.approx(0.5)


@pytest.mark.parametrize("field, value", [("lr", 0.0), ("lr", float("nan")), ("weight_decay", -1.0),
                                          ("warmup_steps", -1), ("grad_clip", 0.0)])
def test_a_bad_setting_is_named(field, value):
    with pytest.raises(ValueError, match=f"optim.{field}"):
        OptimConfig(**{field: value})
