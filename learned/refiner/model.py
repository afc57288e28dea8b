"""The actor-critic tactile refiner (paper II-D, Eq. 4).

Inputs, per candidate: q (29), the frozen tactile embedding z_t of its settled signature (what
a real hand reports after settle-close at q, `learned.tactile.encoder`) and the frozen cloud
feature c_P of the object (`GraspDiffusion.object_feature`). q enters in unit scale: the palm
position in decimetres, the 6-D rotation as is, the joints in radians.

- The critic is an ensemble of ``members`` networks, each a backbone h = MLP([q, z_t, c_P]) and
  a head, Q_k(q | z_t, P) = sigma(g_crit,k(h_k)); trained with class-weighted BCE on the
  simulator label y, each member on its own bootstrap weights of the rows.
- The actor reads member 0's backbone features, detached (its gradient never reaches a
  backbone or a critic head), and proposes a bounded residual Δq = τ·tanh(g_act(h)), with τ
  the refiner's step bound in physical units (`learned.refiner.perturbation.STEP`; the 6-D
  rotation's components by ``rotation_rad``). A phase mask keeps the palm fixed (``joints``)
  or moves everything (``pose``).
- The actor loss (Eq. 4): -w_Q mean_k Q_k(q') + w_c ||q' - q||²_Λ + w_a 1{y=1} ||q' - q||²,
  Λ = diag(1 / τ²), so the step cost is unitless; the second norm is in q's unit scale.

``tactile=False`` is the "without tactile" ablation: the same networks without z_t. The
config records the tactile encoder (model name and weights digest) whose z_t it reads;
`check_encoder` refuses another.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from hand_models import GRASP_DIM
from learned.pretrained import SHIPPED_WEIGHTS, PretrainedModel
from learned.refiner.perturbation import JOINTS, KINDS, POSE, STEP, StepBound
from learned.tactile.encoder import TactileEncoder, mlp
from learned.tensor_files import file_sha256

# The shipped refiners: on the graph encoder's z_t, without tactile input, on the MLP encoder's.
REFINER_WEIGHTS = tuple(SHIPPED_WEIGHTS / name for name in ("tactile_refiner", "tactile_refiner_no_tactile",
                                                    "tactile_refiner_mlp"))
POSITION_UNIT = 0.1  # m: q's palm position enters the networks in decimetres


@dataclass
class ActorLossWeights:
    """w_Q, w_c and w_a of Eq. 4."""

    critic: float = 1.0
    step_cost: float = 0.05
    success_anchor: float = 1.0


@dataclass
class RefinerConfig:
    """Sizes, the step bound τ and the encoder whose z_t the refiner reads (empty: tactile=False)."""

    tactile: bool = True
    encoder_model: str = ""
    encoder_sha256: str = ""
    z_dim: int = 64
    cloud_dim: int = 256
    hidden: int = 128
    members: int = 5
    step: StepBound = field(default_factory=lambda: STEP)


class TactileRefiner(PretrainedModel):
    """The critic ensemble and the actor (see the module doc).

    ``critic_logits(q, z_t, cloud)`` -> (members, B); ``q_value`` -> the ensemble mean of
    sigma (B,); ``propose(q, z_t, cloud, phase)`` -> q + Δq (B, 29).
    """

    model_name, config_class = "tactile-refiner", RefinerConfig
    default_weights = REFINER_WEIGHTS[0]

    def __init__(self, config: RefinerConfig):
        super().__init__()
        self.config = config
        inputs = GRASP_DIM + config.cloud_dim + (config.z_dim if config.tactile else 0)
        h = config.hidden
        self.backbones = nn.ModuleList([mlp([inputs, h, h]) for _ in range(config.members)])
        self.heads = nn.ModuleList([mlp([h, h // 2, 1]) for _ in range(config.members)])
        self.actor = mlp([h, h, GRASP_DIM])
        s = config.step
        tau = torch.tensor([s.position_m] * 3 + [s.rotation_rad] * 6 + [s.joint_rad] * (GRASP_DIM - 9))
        scale = torch.tensor([POSITION_UNIT] * 3 + [1.0] * (GRASP_DIM - 3))
        self.register_buffer("tau", tau, persistent=False)
        self.register_buffer("q_scale", scale, persistent=False)
        self.register_buffer("palm_mask", torch.arange(GRASP_DIM) >= 9, persistent=False)

    def _inputs(self, q, z_t, cloud) -> torch.Tensor:
        q = torch.as_tensor(q, dtype=torch.float32)
        if q.ndim != 2 or q.shape[1] != GRASP_DIM:
            raise ValueError(f"refiner: candidates q must have shape (B, {GRASP_DIM}), got {tuple(q.shape)}")
        parts = [q / self.q_scale, _rows(cloud, self.config.cloud_dim, len(q), "cloud feature")]
        if self.config.tactile:
            if z_t is None:
                raise ValueError("refiner: this refiner reads tactile embeddings; z_t is None")
            parts.append(_rows(z_t, self.config.z_dim, len(q), "tactile embedding z_t"))
        x = torch.cat(parts, dim=-1)
        if not torch.isfinite(x).all():
            raise ValueError("refiner: non-finite values in q, z_t or the cloud feature")
        return x

    def critic_logits(self, q, z_t, cloud) -> torch.Tensor:
        x = self._inputs(q, z_t, cloud)
        return torch.stack([head(backbone(x))[:, 0] for backbone, head in zip(self.backbones, self.heads)])

    def q_value(self, q, z_t, cloud) -> torch.Tensor:
        """The ensemble mean of Q_k (B,)."""
        return torch.sigmoid(self.critic_logits(q, z_t, cloud)).mean(0)

    def step_mask(self, phase: str) -> torch.Tensor:
        """(29,) 1 where phase ``joints`` or ``pose`` may move q."""
        if phase not in KINDS:
            raise ValueError(f"refiner phase '{phase}': expected one of {list(KINDS)}")
        return self.palm_mask.float() if phase == JOINTS else torch.ones(GRASP_DIM, device=self.tau.device)

    def propose(self, q, z_t, cloud, phase: str) -> torch.Tensor:
        """q + Δq, Δq = τ·tanh(g_act(h_0 detached)) on the components ``phase`` moves."""
        x = self._inputs(q, z_t, cloud)
        delta = self.tau * torch.tanh(self.actor(self.backbones[0](x).detach())) * self.step_mask(phase)
        return torch.as_tensor(q, dtype=torch.float32) + delta

    def critic_loss(self, q, z_t, cloud, success: torch.Tensor, bootstrap: torch.Tensor) -> torch.Tensor:
        """Class-weighted BCE of every member on the labels (B,), member k's rows weighted by
        ``bootstrap[k]`` (members, B)."""
        logits = self.critic_logits(q, z_t, cloud)
        y = success.float()
        positive = y.mean().clamp(1e-3, 1 - 1e-3)
        weight = torch.where(success, 0.5 / positive, 0.5 / (1 - positive)) * bootstrap
        losses = F.binary_cross_entropy_with_logits(logits, y.expand_as(logits), reduction="none")
        return (weight * losses).sum() / weight.sum()

    def actor_loss(self, q, z_t, cloud, success: torch.Tensor, phase: str,
                   weights: ActorLossWeights) -> tuple[torch.Tensor, dict[str, float]]:
        """Eq. 4 on candidates q (B, 29) with labels (B,): its gradient is meant for the actor
        only (`actor_parameters`); the critic's members score q' as they are."""
        q = torch.as_tensor(q, dtype=torch.float32)
        q_new = self.propose(q, z_t, cloud, phase)
        delta = q_new - q
        value = torch.sigmoid(self.critic_logits(q_new, z_t, cloud)).mean(0)
        step_cost = ((delta / self.tau) ** 2).sum(-1)
        anchor = success.float() * ((delta / self.q_scale) ** 2).sum(-1)
        loss = (-weights.critic * value + weights.step_cost * step_cost + weights.success_anchor * anchor).mean()
        return loss, {"actor_q": value.mean().item(), "step_cost": step_cost.mean().item()}

    def actor_parameters(self) -> list[nn.Parameter]:
        return list(self.actor.parameters())

    def critic_parameters(self) -> list[nn.Parameter]:
        return [*self.backbones.parameters(), *self.heads.parameters()]

    def check_encoder(self, encoder: TactileEncoder | None) -> None:
        """ValueError unless ``encoder`` is the tactile encoder (model and weights) this
        refiner was trained on (None for a refiner without tactile input)."""
        c = self.config
        if not c.tactile:
            if encoder is not None:
                raise ValueError("refiner without tactile input: it reads no tactile encoder")
            return
        if encoder is None or encoder.weights_dir is None:
            raise ValueError(f"refiner: needs its tactile encoder '{c.encoder_model}' loaded from saved weights")
        digest = file_sha256(Path(encoder.weights_dir) / "model.safetensors")
        if (encoder.model_name, digest) != (c.encoder_model, c.encoder_sha256):
            raise ValueError(f"refiner weights for encoder '{c.encoder_model}' (sha256 {c.encoder_sha256[:12]}), "
                             f"given '{encoder.model_name}' from '{encoder.weights_dir}' (sha256 {digest[:12]})")


@dataclass
class Refined:
    """The outcome of `refine` per candidate: the final q (B, 29), its ensemble value (B,), the
    unrefined candidate's value (B,) and the accepted steps per phase (B,) each."""

    q: torch.Tensor
    value: torch.Tensor
    initial_value: torch.Tensor
    joint_steps: torch.Tensor
    pose_steps: torch.Tensor

    @property
    def refused(self) -> torch.Tensor:
        """(B,) True where the no-op (the unrefined candidate) was kept."""
        return (self.joint_steps + self.pose_steps) == 0


@torch.no_grad()
def refine(refiner: TactileRefiner, q, z_t, cloud, joint_lower, joint_upper, joint_steps: int = 3,
           pose_steps: int = 3, step_scale: float = 1.0, min_gain: float = 0.0) -> Refined:
    """Test-time refinement: up to ``joint_steps`` actor steps that move the joints only, then
    up to ``pose_steps`` that move everything, each kept only where it raises the ensemble
    mean critic by more than ``min_gain`` above the best so far (the unrefined q, the no-op,
    included; 0: strictly), joints clipped to their limits. ``step_scale`` multiplies the
    actor's step Δq (1: as trained; below 1 the bound τ shrinks). A candidate stops at its
    first rejected step (the actor is deterministic: it would propose the same step again).
    z_t stays that of the verified q."""
    if not (0 < step_scale <= 1 and min_gain >= 0):
        raise ValueError(f"refine: step_scale must be in (0, 1] and min_gain >= 0, got {step_scale}, {min_gain}")
    current = torch.as_tensor(q, dtype=torch.float32).clone()
    lower = torch.tensor(np.asarray(joint_lower), dtype=torch.float32)
    upper = torch.tensor(np.asarray(joint_upper), dtype=torch.float32)
    best = refiner.q_value(current, z_t, cloud)
    initial = best.clone()
    accepted = {}
    for phase, steps in ((JOINTS, joint_steps), (POSE, pose_steps)):
        active = torch.ones(len(current), dtype=torch.bool)
        count = torch.zeros(len(current), dtype=torch.long)
        for _ in range(steps):
            proposal = current + step_scale * (refiner.propose(current, z_t, cloud, phase) - current)
            proposal[:, 9:] = torch.maximum(torch.minimum(proposal[:, 9:], upper), lower)
            value = refiner.q_value(proposal, z_t, cloud)
            better = active & (value > best + min_gain)
            current[better], best[better] = proposal[better], value[better]
            count += better.long()
            active &= better
        accepted[phase] = count
    return Refined(current, best, initial, accepted[JOINTS], accepted[POSE])


def refiner_config_for(encoder: TactileEncoder | None, cloud_dim: int, **sizes) -> RefinerConfig:
    """A config that reads ``encoder``'s z_t (None: the "without tactile" ablation)."""
    if encoder is None:
        return RefinerConfig(tactile=False, cloud_dim=cloud_dim, **sizes)
    if encoder.weights_dir is None:
        raise ValueError("refiner: its tactile encoder must be loaded from saved weights (to record their digest)")
    return RefinerConfig(tactile=True, encoder_model=encoder.model_name,
                         encoder_sha256=file_sha256(Path(encoder.weights_dir) / "model.safetensors"),
                         z_dim=encoder.config.z_dim, cloud_dim=cloud_dim, **sizes)


def _rows(values, width: int, rows: int, what: str) -> torch.Tensor:
    values = torch.as_tensor(values, dtype=torch.float32)
    values = values[None] if values.ndim == 1 else values
    if values.shape[-1] != width or values.ndim != 2:
        raise ValueError(f"refiner: {what} must have {width} values per candidate, got shape {tuple(values.shape)}")
    if len(values) == 1 and rows != 1:
        values = values.expand(rows, width)
    if len(values) != rows:
        raise ValueError(f"refiner: {rows} candidates but {len(values)} rows of {what}")
    return values

