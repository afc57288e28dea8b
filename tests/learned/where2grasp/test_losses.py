import itertools
import math

import torch

from learned.where2grasp.losses import masked_huber, plackett_luce, where2grasp_loss


def brute_plackett_luce(s, target, mask):
    items = [i for i in range(len(s)) if mask[i]]
    order = sorted(items, key=lambda i: -float(target[i]))
    total = 0.0
    for k, i in enumerate(order):
        total -= float(s[i]) - math.log(sum(math.exp(float(s[j])) for j in order[k:]))
    return total / len(order)


def test_plackett_luce_matches_brute_force():
    g = torch.Generator().manual_seed(0)
    for n in (1, 2, 5, 7):
        s, target = torch.rand(n, generator=g), torch.rand(n, generator=g)
        mask = torch.rand(n, generator=g) > 0.3
        mask[0] = True
        got = plackett_luce(s[None], target[None], mask[None])
        assert abs(float(got) - brute_plackett_luce(s, target, mask)) < 1e-5


def test_plackett_luce_batch_is_mean_and_skips_empty_masks():
    g = torch.Generator().manual_seed(1)
    s, t = torch.rand(3, 6, generator=g), torch.rand(3, 6, generator=g)
    m = torch.ones(3, 6, dtype=torch.bool)
    m[2] = False
    expect = (brute_plackett_luce(s[0], t[0], m[0]) + brute_plackett_luce(s[1], t[1], m[1])) / 2
    assert abs(float(plackett_luce(s, t, m)) - expect) < 1e-5


def test_plackett_luce_prefers_the_target_order_and_has_finite_gradients():
    target = torch.tensor([0.9, 0.1, 0.5, 0.3])
    losses = {perm: float(plackett_luce(torch.tensor(perm, dtype=torch.float32) * 3, target, torch.ones(4, dtype=bool)))
              for perm in itertools.permutations([3, 0, 2, 1])}
    assert min(losses, key=losses.get) == (3, 0, 2, 1)
    s = torch.rand(2, 5, requires_grad=True)
    mask = torch.tensor([[1, 1, 0, 1, 0], [0, 0, 0, 0, 0]], dtype=torch.bool)
    plackett_luce(s, torch.rand(2, 5), mask).backward()
    assert torch.isfinite(s.grad).all() and float(s.grad[0, 2].abs()) == 0.0


def test_masked_huber_and_total():
    s, t = torch.tensor([[0.0, 1.0, 0.5]]), torch.tensor([[0.05, 0.0, 0.5]])
    m = torch.tensor([[True, True, False]])
    expect = (0.5 * 0.05 ** 2 + 0.1 * (1.0 - 0.05)) / 2
    assert abs(float(masked_huber(s, t, m, 0.1)) - expect) < 1e-7
    total, terms = where2grasp_loss(s, t, m, lambda_reg=2.0, lambda_rank=0.5)
    assert abs(float(total) - (2.0 * terms["huber"] + 0.5 * terms["rank"])) < 1e-6
