"""Self-supervised pretraining of the tactile encoders (paper II-D): three losses, then frozen.

- Masked autoencoding: a random subset of links (at least one per signature) has its pressures
  hidden (`mask_links`); the encoder's link features reconstruct the hidden log-pressures, a
  mean squared error over the hidden taxels only (`masked_reconstruction_loss`).
- SimSiam: two augmentations of one signature (`augment`: per-link gain, taxel noise, dead
  taxels) through encoder, projector and predictor, -cos(p1, sg(z2)) / 2 - cos(p2, sg(z1)) / 2
  (`simsiam_loss`; sg: stop-gradient).
- Force alignment: each link's feature predicts its net contact wrench (simulator truth, a
  target only), a mean squared error in units of ``wrench_scale`` (`force_alignment_loss`).

`pretraining_loss` runs one batch: the first view masked (reconstruction, z1), the second
whole (force alignment, z2).
"""

from __future__ import annotations

import dataclasses

import torch
import torch.nn.functional as F

from learned.tactile.encoder import TactileEncoder


@dataclasses.dataclass
class AugmentConfig:
    """A view of a signature: each link's pressures times a gain, log-uniform in
    ``gain_range``; each taxel times (1 + ``noise`` N(0, 1)), floored at 0; and each taxel
    dead (0) with probability ``dead_fraction``."""

    gain_range: tuple[float, float] = (0.8, 1.25)
    noise: float = 0.05
    dead_fraction: float = 0.05


@dataclasses.dataclass
class PretrainingWeights:
    """The mask ratio and the weight of each loss."""

    mask_ratio: float = 0.3
    reconstruction: float = 1.0
    simsiam: float = 1.0
    force: float = 1.0


def augment(pressure: torch.Tensor, taxel_link: torch.Tensor, config: AugmentConfig,
            generator: torch.Generator) -> torch.Tensor:
    """One view (B, T) of pressures (B, T); ``taxel_link`` (T,) is each taxel's link index."""
    low, high = torch.log(torch.tensor(config.gain_range, dtype=pressure.dtype))
    links = int(taxel_link.max()) + 1
    def draw(sample, *shape):
        return sample(*shape, generator=generator, device=generator.device).to(pressure)
    gain = torch.exp(low + (high - low) * draw(torch.rand, len(pressure), links))
    noise = 1 + config.noise * draw(torch.randn, *pressure.shape)
    alive = (draw(torch.rand, *pressure.shape) >= config.dead_fraction).to(pressure)
    return (pressure * gain[:, taxel_link] * noise).clamp(min=0) * alive


def mask_links(batch: int, links: int, ratio: float, generator: torch.Generator) -> torch.Tensor:
    """(batch, links) bool: round(ratio * links) random links per row, at least one."""
    count = max(1, round(ratio * links))
    order = torch.rand(batch, links, generator=generator, device=generator.device).argsort(dim=1)
    return order < count


def masked_reconstruction_loss(predicted: torch.Tensor, target: torch.Tensor, hidden: torch.Tensor) -> torch.Tensor:
    """Mean squared error over the hidden taxels (B, T) bool only."""
    if not hidden.any():
        raise ValueError("masked reconstruction: no taxel is hidden")
    return ((predicted - target)[hidden] ** 2).mean()


def simsiam_loss(p1: torch.Tensor, z1: torch.Tensor, p2: torch.Tensor, z2: torch.Tensor) -> torch.Tensor:
    """-cos(p1, sg(z2)) / 2 - cos(p2, sg(z1)) / 2, averaged over the batch (minimum -1)."""
    first = F.cosine_similarity(p1, z2.detach(), dim=-1).mean()
    second = F.cosine_similarity(p2, z1.detach(), dim=-1).mean()
    return -(first + second) / 2


def force_alignment_loss(predicted: torch.Tensor, target: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """Mean squared error of wrenches (B, 16, 6), each component divided by ``scale`` (6,)."""
    return (((predicted - target) / scale) ** 2).mean()


def wrench_r2(predicted: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
    """R^2 of predicted wrenches (N, 16, 6), every link's rows pooled: each component's
    1 - SS_res / SS_tot (about the component's mean), averaged over the torque components,
    over the force components, and over all six."""
    predicted, target = predicted.reshape(-1, 6).double(), target.reshape(-1, 6).double()
    per_component = 1 - ((predicted - target) ** 2).sum(0) / ((target - target.mean(0)) ** 2).sum(0)
    return {"torque": float(per_component[:3].mean()), "force": float(per_component[3:].mean()),
            "all": float(per_component.mean())}


def pretraining_loss(encoder: TactileEncoder, pressure: torch.Tensor, joint_angles: torch.Tensor,
                     wrenches: torch.Tensor, augmentation: AugmentConfig, weights: PretrainingWeights,
                     generator: torch.Generator) -> tuple[torch.Tensor, dict[str, float]]:
    """(total loss, each term) of one batch of signatures (see the module doc)."""
    taxel_link = encoder.taxel_link
    view1 = augment(pressure, taxel_link, augmentation, generator)
    view2 = augment(pressure, taxel_link, augmentation, generator)
    masked = mask_links(len(pressure), len(encoder.sizes), weights.mask_ratio, generator).to(pressure.device)
    first = encoder.embed(view1, joint_angles, masked)
    second = encoder.embed(view2, joint_angles)
    hidden = masked[:, taxel_link]
    reconstruction = masked_reconstruction_loss(encoder.decode_pressure(first.links), encoder.log_pressure(pressure),
                                                hidden)
    z1, z2 = encoder.projector(first.z), encoder.projector(second.z)
    simsiam = simsiam_loss(encoder.predictor(z1), z1, encoder.predictor(z2), z2)
    scale = torch.tensor(encoder.config.wrench_scale, device=pressure.device)
    force = force_alignment_loss(encoder.predict_wrenches(second.links), wrenches, scale)
    total = weights.reconstruction * reconstruction + weights.simsiam * simsiam + weights.force * force
    return total, {"reconstruction": reconstruction.item(), "simsiam": simsiam.item(), "force": force.item()}
