"""Where2Grasp losses (paper Eq. 1-2): masked Huber regression and Plackett-Luce listwise ranking."""

import torch

_EXCLUDED = -1.0e4  # score given to points outside M: exp() of it vanishes, gradients stay finite


def masked_huber(s: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, delta: float = 0.1) -> torch.Tensor:
    """Mean Huber loss over the points in `mask` (all (B, N)); 0 if the mask is empty."""
    mask = mask.bool()
    per = torch.nn.functional.huber_loss(s, target.to(s.dtype), delta=delta, reduction="none")
    return (per * mask).sum() / mask.sum().clamp_min(1)


def plackett_luce(s: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, temperature: float = 1.0) -> torch.Tensor:
    """Eq. 2, per cloud: -(1/|M|) sum_i log(exp(s_pi(i)) / sum_{j >= i} exp(s_pi(j))), pi sorting
    the targets in M descending; scores are divided by `temperature` (1 = Eq. 2). Mean over the
    clouds (B, N) with a nonempty mask."""
    mask = mask.bool()
    if s.ndim == 1:
        s, target, mask = s[None], target[None], mask[None]
    key = torch.where(mask, target.to(s.dtype), torch.full_like(s, -torch.inf))
    order = key.argsort(dim=-1, descending=True, stable=True)
    z = torch.gather(s / temperature, -1, order)
    valid = torch.gather(mask, -1, order)
    z = torch.where(valid, z, torch.full_like(z, _EXCLUDED))
    tail = torch.logcumsumexp(z.flip(-1), dim=-1).flip(-1)  # log sum_{j >= i} exp(z_j)
    count = valid.sum(-1)
    per_cloud = -((z - tail) * valid).sum(-1) / count.clamp_min(1)
    has = count > 0
    return per_cloud[has].mean() if has.any() else s.sum() * 0.0


def where2grasp_loss(s: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, lambda_reg: float = 1.0,
                     lambda_rank: float = 0.1, huber_delta: float = 0.1,
                     rank_temperature: float = 1.0) -> tuple[torch.Tensor, dict[str, float]]:
    """L = lambda_reg * Huber + lambda_rank * PL (Eq. 1), and its terms as floats."""
    reg = masked_huber(s, target, mask, huber_delta)
    rank = plackett_luce(s, target, mask, rank_temperature)
    return lambda_reg * reg + lambda_rank * rank, {"huber": reg.item(), "rank": rank.item()}
