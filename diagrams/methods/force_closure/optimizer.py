"""Annealed force-closure grasp optimisation, batched over candidates (DexGraspNet's scheme).

Each iteration proposes, for every candidate, an RMS-normalised gradient step on q (palm
position, 6-D rotation and joints, each group with its own step size) and jumps each contact
to a random candidate with probability `switch_probability`; a proposal is accepted by the Metropolis rule
u < exp((E - E') / T), u ~ U(0, 1), with the temperature T and the step decaying in stages.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from diagrams.methods.force_closure.config import ForceClosureConfig
from diagrams.methods.force_closure.energies import GraspEnergy
from diagrams.methods.force_closure.initialization import initial_grasps
from hand_models import HandSpec, matrix_to_rotation_6d, rotation_6d_to_matrix
from object_models.sdf_torch import TorchSdf


@dataclasses.dataclass
class ForceClosureResult:
    """Optimised grasps q (B, 29) with joints inside their limits, and at those q the total
    energy (B,), each term {name: (B,)} (unweighted) and the contact candidates used (B, K)."""

    q: torch.Tensor
    energy: torch.Tensor
    terms: dict[str, torch.Tensor]
    contact_index: torch.Tensor


def _with_gradient(energy_fn: GraspEnergy, q: torch.Tensor, contact_index: torch.Tensor):
    q = q.detach().requires_grad_(True)
    energy, _ = energy_fn(q, contact_index)
    (gradient,) = torch.autograd.grad(energy.sum(), q)
    return energy.detach(), gradient


def optimize_grasps(spec: HandSpec, sdf: TorchSdf, points_O, normals_O, num_candidates: int,
                    generator: torch.Generator, config: ForceClosureConfig | None = None,
                    dtype: torch.dtype = torch.float32) -> ForceClosureResult:
    """Optimises `num_candidates` grasps on one object, on the device of the SDF's grids.

    points_O, normals_O (N, 3): the object's surface points and outward normals in O (arrays or
    tensors); initial palms face them and E_pen uses `config.object_points` of them. Every
    random draw comes from `generator`, so a seed fixes the result.
    """
    config = config if config is not None else ForceClosureConfig()
    device = sdf.volumes.device
    points_O = torch.as_tensor(np.asarray(points_O), dtype=dtype, device=device)
    normals_O = torch.as_tensor(np.asarray(normals_O), dtype=dtype, device=device)
    if points_O.ndim != 2 or points_O.shape[1] != 3 or points_O.shape != normals_O.shape or len(points_O) == 0:
        raise ValueError(f"force-closure optimiser: points_O and normals_O must both have shape (N, 3) with "
                         f"N > 0, got {tuple(points_O.shape)} and {tuple(normals_O.shape)}")
    if num_candidates < 1:
        raise ValueError(f"force-closure optimiser: num_candidates must be at least 1, got {num_candidates}")

    def draw(fn, *args):
        return fn(*args, generator=generator, device=generator.device).to(device)

    sample = draw(torch.randperm, len(points_O))[: config.object_points]
    energy_fn = GraspEnergy(spec, config, sdf, points_O[sample])
    B, K, C = num_candidates, config.num_contacts, len(energy_fn.candidates)

    q = initial_grasps(spec, config, points_O, normals_O, B, generator)
    contact_index = draw(torch.randint, C, (B, K))
    energy, gradient = _with_gradient(energy_fn, q, contact_index)
    mean_square = torch.zeros_like(q[0] if config.rms_shared else q)
    group_step = torch.tensor([config.step_translation] * 3 + [config.step_rotation] * 6
                              + [config.step_joint] * (q.shape[1] - 9), dtype=dtype, device=device)
    for step in range(config.iterations):
        step_size = group_step * config.step_decay ** (step // config.step_period)
        temperature = config.temperature * config.temperature_decay ** (step // config.annealing_period)
        square = (gradient ** 2).mean(0) if config.rms_shared else gradient ** 2
        mean_square = config.rms_mu * square + (1 - config.rms_mu) * mean_square
        proposal = q - step_size * gradient / (mean_square.sqrt() + 1e-6)
        proposal = torch.cat([proposal[:, :3], matrix_to_rotation_6d(rotation_6d_to_matrix(proposal[:, 3:9])),
                              proposal[:, 9:]], dim=-1)
        switch = draw(torch.rand, B, K) < config.switch_probability
        proposed_index = torch.where(switch, draw(torch.randint, C, (B, K)), contact_index)
        new_energy, new_gradient = _with_gradient(energy_fn, proposal, proposed_index)
        accept = draw(torch.rand, B) < torch.exp((energy - new_energy) / temperature)
        q = torch.where(accept[:, None], proposal, q)
        contact_index = torch.where(accept[:, None], proposed_index, contact_index)
        gradient = torch.where(accept[:, None], new_gradient, gradient)
        energy = torch.where(accept, new_energy, energy)

    # The limits in `dtype`, rounded inward, so the clamped joints are inside them in float64 too.
    lower, upper = (torch.tensor(a, dtype=dtype, device=device) for a in (spec.lower, spec.upper))
    lower_64, upper_64 = (torch.tensor(a, dtype=torch.float64, device=device) for a in (spec.lower, spec.upper))
    lower = torch.where(lower.double() < lower_64, torch.nextafter(lower, upper), lower)
    upper = torch.where(upper.double() > upper_64, torch.nextafter(upper, lower), upper)
    q = torch.cat([q[:, :9], torch.maximum(torch.minimum(q[:, 9:], upper), lower)], dim=-1).detach()
    with torch.no_grad():
        energy, terms = energy_fn(q, contact_index)
    return ForceClosureResult(q, energy, terms, contact_index)
