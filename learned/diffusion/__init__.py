"""Diffusion building blocks (x0-prediction, paper II-C), split as in diffusion_policy:

- `schedule`: the cosine noise schedule, forward noising, DDPM posterior and DDIM steps;
- `denoiser`: the network, a FiLM-conditioned residual MLP x0_hat = f(x_t, t, c);
- `sampler`: the sampling loop with classifier-free guidance (Eq. 3) and the training loss.

The null condition of classifier-free guidance is the zero vector c = 0.
"""

from learned.diffusion.denoiser import Denoiser, DenoiserConfig
from learned.diffusion.sampler import sample, x0_loss
from learned.diffusion.schedule import NoiseSchedule, ScheduleConfig

__all__ = ["Denoiser", "DenoiserConfig", "NoiseSchedule", "ScheduleConfig", "sample", "x0_loss"]
