"""Sampling with classifier-free guidance, and the x0-prediction training loss (paper II-C).

`denoiser` is any module called as denoiser(x_t (B, D), t (B,) long, c (B, C)) -> x0_hat (B, D)
with a `data_dim` attribute, e.g. `learned.diffusion.Denoiser`. The null condition is c = 0.
All randomness comes from the `generator` passed in; noise is drawn on its device.
"""

from __future__ import annotations

import torch
from torch import nn

from learned.diffusion.schedule import NoiseSchedule


def _randn(shape: tuple[int, ...], generator: torch.Generator, like: torch.Tensor) -> torch.Tensor:
    return torch.randn(shape, generator=generator, device=generator.device, dtype=like.dtype).to(like.device)


def guided_x0(denoiser: nn.Module, x_t: torch.Tensor, t: int, cond: torch.Tensor, w_cfg: float = 1.0) -> torch.Tensor:
    """x0_hat (B, D) at timestep t. For w_cfg != 1, Eq. (3): x0_hat(0) + w_cfg (x0_hat(c) - x0_hat(0)),
    from one batched forward of [c; 0]; for w_cfg = 1, the conditional forward alone."""
    B = x_t.shape[0]
    if w_cfg == 1.0:
        return denoiser(x_t, torch.full((B,), t, dtype=torch.long, device=x_t.device), cond)
    tt = torch.full((2 * B,), t, dtype=torch.long, device=x_t.device)
    x0_c, x0_u = denoiser(torch.cat([x_t, x_t]), tt, torch.cat([cond, torch.zeros_like(cond)])).chunk(2)
    return x0_u + w_cfg * (x0_c - x0_u)


@torch.no_grad()
def sample(denoiser: nn.Module, schedule: NoiseSchedule, cond: torch.Tensor, steps: int | None,
           generator: torch.Generator, method: str = "ddim", w_cfg: float = 1.0, clip: float | None = None,
           eta: float = 0.0) -> torch.Tensor:
    """Samples x0 (B, D), one per condition row of cond (B, C), from x_T ~ N(0, I).

    steps: the sampling timesteps, `schedule.timesteps(steps)` (None: all T);
    method: "ddim" (`schedule.ddim_step` with `eta`, 0 = deterministic given x_T) or "ddpm"
    (`schedule.posterior_step`, fresh noise at every step but the last);
    w_cfg >= 1: the guidance weight of Eq. (3) (1 = the conditional model alone);
    clip: x0_hat is clamped to [-clip, clip] at every step when given.
    Call it with the denoiser in eval mode (dropout off).
    """
    if method not in ("ddim", "ddpm"):
        raise ValueError(f"sample: method '{method}' is neither 'ddim' nor 'ddpm'")
    if w_cfg < 1.0:
        raise ValueError(f"sample: guidance weight w_cfg = {w_cfg} < 1 (Eq. 3 needs w_cfg >= 1)")
    if method == "ddpm" and eta != 0.0:
        raise ValueError(f"sample: eta = {eta} applies to 'ddim' only")
    timesteps = schedule.timesteps(steps)
    x = _randn((cond.shape[0], denoiser.data_dim), generator, cond)
    for i, t in enumerate(timesteps):
        t_prev = timesteps[i + 1] if i + 1 < len(timesteps) else -1
        x0_hat = guided_x0(denoiser, x, t, cond, w_cfg)
        if clip is not None:
            x0_hat = x0_hat.clamp(-clip, clip)
        last = t_prev == -1
        if method == "ddpm":
            x = schedule.posterior_step(x, t, t_prev, x0_hat, None if last else _randn(x.shape, generator, x))
        else:
            noise = _randn(x.shape, generator, x) if eta > 0.0 and not last else None
            x = schedule.ddim_step(x, t, t_prev, x0_hat, eta, noise)
    return x


def x0_loss(denoiser: nn.Module, schedule: NoiseSchedule, x0: torch.Tensor, cond: torch.Tensor,
            generator: torch.Generator, p_cfg: float = 0.0) -> torch.Tensor:
    """The x0-prediction loss: mean over the batch of ||x0 - denoiser(x_t, t, c')||^2 / D, with t ~ U{0..T-1},
    x_t = `schedule.q_sample(x0, t, eps)`, eps ~ N(0, I), and c' = 0 for each row with probability p_cfg
    (classifier-free guidance dropout), else c. x0 (B, D), cond (B, C) -> scalar."""
    if not 0.0 <= p_cfg <= 1.0:
        raise ValueError(f"x0_loss: p_cfg = {p_cfg} outside [0, 1]")
    B = x0.shape[0]
    t = torch.randint(0, schedule.num_steps, (B,), generator=generator, device=generator.device).to(x0.device)
    x_t = schedule.q_sample(x0, t, _randn(tuple(x0.shape), generator, x0))
    drop = torch.rand(B, generator=generator, device=generator.device).to(x0.device) < p_cfg
    cond = torch.where(drop[:, None], torch.zeros_like(cond), cond)
    return nn.functional.mse_loss(denoiser(x_t, t, cond), x0)
