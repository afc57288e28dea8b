"""The cosine noise schedule (Nichol & Dhariwal 2021) and the steps of x0-prediction samplers.

Timesteps are integers t = 0 .. T-1, with

    alpha_bar(tau) = cos^2(pi/2 (tau + s) / (1 + s)),
    beta_t = min(1 - alpha_bar((t+1)/T) / alpha_bar(t/T), max_beta),
    alpha_t = 1 - beta_t,    alpha_bar_t = prod_{u <= t} alpha_u,

so alpha_bar_t decreases in (0, 1); clipping beta_t at max_beta keeps alpha_bar_{T-1} > 0.
By convention alpha_bar_{-1} = 1: a step to t_prev = -1 ends at the clean sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class ScheduleConfig:
    num_steps: int = 100  # T training timesteps
    offset: float = 0.008  # s of the cosine schedule (keeps beta_0 from vanishing)
    max_beta: float = 0.999  # beta_t clip

    def __post_init__(self):
        if self.num_steps < 1:
            raise ValueError(f"ScheduleConfig: num_steps = {self.num_steps} must be >= 1")
        if not 0.0 < self.max_beta < 1.0:
            raise ValueError(f"ScheduleConfig: max_beta = {self.max_beta} must lie in (0, 1)")


class NoiseSchedule:
    """betas, alphas, alpha_bar (T,) in float64 on the CPU; the step methods take integer timesteps."""

    def __init__(self, config: ScheduleConfig | None = None):
        self.config = config = config if config is not None else ScheduleConfig()
        T, s = config.num_steps, config.offset
        tau = torch.arange(T + 1, dtype=torch.float64) / T
        f = torch.cos((tau + s) / (1 + s) * math.pi / 2) ** 2
        self.betas = (1 - f[1:] / f[:-1]).clamp(max=config.max_beta)
        self.alphas = 1 - self.betas
        self.alpha_bar = torch.cumprod(self.alphas, dim=0)

    @property
    def num_steps(self) -> int:
        return self.config.num_steps

    def _alpha_bar(self, t: int) -> float:
        if not -1 <= t < self.num_steps:
            raise ValueError(f"NoiseSchedule: timestep {t} outside [-1, {self.num_steps - 1}]")
        return 1.0 if t == -1 else float(self.alpha_bar[t])

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """x_t = sqrt(alpha_bar_t) x0 + sqrt(1 - alpha_bar_t) eps for x0, noise eps (B, ...) and t (B,) long."""
        ab = self.alpha_bar.to(x0.device)[t].to(x0.dtype).reshape(-1, *[1] * (x0.ndim - 1))
        return ab.sqrt() * x0 + (1 - ab).sqrt() * noise

    def timesteps(self, steps: int | None = None) -> list[int]:
        """`steps` timesteps evenly spaced from T-1 down to 0 (all T when None), for a sampler's loop."""
        steps = self.num_steps if steps is None else steps
        if not 1 <= steps <= self.num_steps:
            raise ValueError(f"NoiseSchedule: {steps} sampling steps, expected 1 .. {self.num_steps}")
        return torch.linspace(self.num_steps - 1, 0, steps, dtype=torch.float64).round().long().tolist()

    def posterior_step(self, x_t: torch.Tensor, t: int, t_prev: int, x0_hat: torch.Tensor,
                       noise: torch.Tensor | None) -> torch.Tensor:
        """A DDPM ancestral step, a draw of q(x_{t_prev} | x_t, x0 = x0_hat): with a = alpha_bar_t,
        a' = alpha_bar_{t_prev}, alpha = a / a' and beta = 1 - alpha (t_prev = t - 1 gives the usual beta_t),

            mean = sqrt(a') beta / (1 - a) x0_hat + sqrt(alpha) (1 - a') / (1 - a) x_t,
            var  = beta (1 - a') / (1 - a),    x_{t_prev} = mean + sqrt(var) noise.

        A skipping t_prev < t - 1 is the respaced chain's posterior. At t_prev = -1, var = 0 and the
        step returns x0_hat; `noise` (standard normal, like x_t) may then be None.
        """
        a, a_prev = self._alpha_bar(t), self._alpha_bar(t_prev)
        alpha = a / a_prev
        beta = 1 - alpha
        mean = (math.sqrt(a_prev) * beta / (1 - a)) * x0_hat + (math.sqrt(alpha) * (1 - a_prev) / (1 - a)) * x_t
        var = beta * (1 - a_prev) / (1 - a)
        if t_prev == -1:
            return mean
        if noise is None:
            raise ValueError(f"NoiseSchedule.posterior_step: noise is needed for the step {t} -> {t_prev}")
        return mean + math.sqrt(var) * noise

    def ddim_step(self, x_t: torch.Tensor, t: int, t_prev: int, x0_hat: torch.Tensor, eta: float = 0.0,
                  noise: torch.Tensor | None = None) -> torch.Tensor:
        """A DDIM step (Song et al. 2021) from an x0 prediction: with a = alpha_bar_t, a' = alpha_bar_{t_prev},

            eps_hat = (x_t - sqrt(a) x0_hat) / sqrt(1 - a),
            sigma   = eta sqrt((1 - a') / (1 - a) (1 - a / a')),
            x_{t_prev} = sqrt(a') x0_hat + sqrt(1 - a' - sigma^2) eps_hat + sigma noise.

        eta = 0 is deterministic (noise unused); eta = 1 is the DDPM posterior step.
        """
        a, a_prev = self._alpha_bar(t), self._alpha_bar(t_prev)
        eps_hat = (x_t - math.sqrt(a) * x0_hat) / math.sqrt(1 - a)
        sigma = eta * math.sqrt((1 - a_prev) / (1 - a) * (1 - a / a_prev))
        x_prev = math.sqrt(a_prev) * x0_hat + math.sqrt(max(1 - a_prev - sigma ** 2, 0.0)) * eps_hat
        if sigma == 0.0:
            return x_prev
        if noise is None:
            raise ValueError(f"NoiseSchedule.ddim_step: noise is needed for eta = {eta} at the step {t} -> {t_prev}")
        return x_prev + sigma * noise
