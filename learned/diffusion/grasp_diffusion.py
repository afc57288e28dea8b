"""The palm-anchored hierarchical grasp diffusion model (paper II-C) and its unanchored baseline.

A `DiffusionStage` is one conditional x0-prediction model: a PointNet++ encoder gives c_P of
the object cloud (with the Where2Grasp score as an extra channel when the stage uses it), an
MLP embeds the stage's own input, and the FiLM residual denoiser is conditioned on
c = [c_P, embedding]. Classifier-free guidance drops c to 0 (training, probability p_cfg)
and mixes the two predictions by Eq. (3) at inference.

`GraspDiffusion` with ``anchored=True`` (the paper's generator):
1. Palm stage: given an anchor point a (drawn with Pr(i) ∝ exp(beta s_i)) and its normal n_a,
   sample the palm position x = p_OH, as the offset (x - p_a) / palm_offset_scale; its
   condition is [c_P(P, s), MLP(p_a, n_a)].
2. Hand stage: re-centre the cloud at x (P - x) and sample the full q, its position as the
   offset (p_OH - x) / hand_offset_scale; its condition is [c_P(P - x, s), MLP(x)]. The
   encoder's SA levels see only offsets between points, so the re-centred feature is computed
   exactly from the object's SA features (`PointNet2Encoder.pool(..., origin=x)`).
With ``anchored=False`` (a DexDiffuser-like baseline) there is one stage: the full q, its
position as p_OH / position_scale, conditioned on c_P(P) alone (no score channel, no anchor).

Rotations are the 6-D representation (unit scale); joint angles are mapped from their limits
to [-1, 1]. Weights: `save_pretrained` / `from_pretrained` (`learned.pretrained`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import torch
from torch import nn

from hand_models import GRASP_DIM, HandSpec, matrix_to_rotation_6d, rotation_6d_to_matrix
from learned.diffusion import Denoiser, DenoiserConfig, NoiseSchedule, ScheduleConfig, sample, x0_loss
from learned.points.cloud_checks import check_cloud
from learned.points.ops import farthest_point_sample, repeated_index
from learned.points.pointnet2 import PointNet2Config, PointNet2Encoder
from learned.pretrained import SHIPPED_WEIGHTS, PretrainedModel
from learned.where2grasp.model import check_points, sample_anchors

ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS = SHIPPED_WEIGHTS / "palm_diffusion", SHIPPED_WEIGHTS / "diffusion_unanchored"


def _encoder_default() -> PointNet2Config:
    return PointNet2Config(centroids=(128, 32), radii=(0.02, 0.05), neighbours=(32, 32), feature_dim=256)


def _hand_denoiser_default() -> DenoiserConfig:
    return DenoiserConfig(width=256, blocks=3, time_embed_dim=64)


def _palm_denoiser_default() -> DenoiserConfig:
    return DenoiserConfig(width=128, blocks=3, time_embed_dim=64)


@dataclass
class GraspDiffusionConfig:
    """Every size and constant of the model; `joint_lower` / `joint_upper` come from the hand."""

    anchored: bool = True
    joint_lower: tuple[float, ...] = ()
    joint_upper: tuple[float, ...] = ()
    encoder: PointNet2Config = field(default_factory=_encoder_default)
    hand_denoiser: DenoiserConfig = field(default_factory=_hand_denoiser_default)  # data_dim, cond_dim set here
    palm_denoiser: DenoiserConfig = field(default_factory=_palm_denoiser_default)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    embed_dim: int = 64  # MLP embedding of the anchor (palm stage) or the palm position (hand stage)
    num_points: int = 512  # cloud size the encoders see (a random subset in training, FPS at inference)
    palm_offset_scale: float = 0.05  # m; palm position relative to its anchor
    hand_offset_scale: float = 0.01  # m; p_OH relative to the sampled palm position
    position_scale: float = 0.1  # m; p_OH in O (unanchored)
    p_cfg: float = 0.1  # conditioning dropout in training
    beta: float = 10.0  # anchor softmax temperature, Pr(i) ∝ exp(beta s_i)
    sampling_steps: int = 25  # DDIM steps
    w_cfg: float = 1.5  # guidance weight at inference (Eq. 3), >= 1

    @classmethod
    def for_hand(cls, hand: HandSpec, **overrides) -> GraspDiffusionConfig:
        """The config with ``hand``'s joint limits (and any other field overridden)."""
        return cls(joint_lower=tuple(map(float, hand.lower)), joint_upper=tuple(map(float, hand.upper)), **overrides)


class DiffusionStage(nn.Module):
    """One conditional model: c = [c_P, MLP(stage input)] -> x0_hat of a D-dimensional target."""

    def __init__(self, encoder: PointNet2Config, denoiser: DenoiserConfig, data_dim: int, embed_in: int,
                 embed_dim: int):
        super().__init__()
        self.encoder = PointNet2Encoder(encoder)
        self.embed = (nn.Sequential(nn.Linear(embed_in, embed_dim), nn.SiLU(), nn.Linear(embed_dim, embed_dim))
                      if embed_in else None)
        cond_dim = encoder.feature_dim + (embed_dim if embed_in else 0)
        self.denoiser = Denoiser(dataclasses.replace(denoiser, data_dim=data_dim, cond_dim=cond_dim))

    def condition(self, feature: torch.Tensor, stage_input: torch.Tensor | None) -> torch.Tensor:
        """c (B, C) from the object feature c_P (B, F) and the stage input (B, embed_in)."""
        return feature if self.embed is None else torch.cat([feature, self.embed(stage_input)], dim=-1)


@dataclass
class GraspSamples:
    """K·M sampled grasps q (K·M, 29), their anchor point indices (-1: unanchored) and palm
    positions x (K·M, 3) (the sampled palm stage output; p_OH for the unanchored model)."""

    q: torch.Tensor
    anchor_index: torch.Tensor
    palm_O: torch.Tensor


class GraspDiffusion(PretrainedModel):
    """The hierarchical (``anchored``) or the single-stage grasp diffusion model; see the module doc."""

    model_name, config_class, default_weights = "grasp_diffusion", GraspDiffusionConfig, ANCHORED_WEIGHTS

    def __init__(self, config: GraspDiffusionConfig):
        super().__init__()
        if len(config.joint_lower) != GRASP_DIM - 9 or len(config.joint_upper) != GRASP_DIM - 9:
            raise ValueError(f"GraspDiffusionConfig: joint_lower and joint_upper need {GRASP_DIM - 9} entries "
                             f"(use GraspDiffusionConfig.for_hand)")
        self.config = c = config
        extra = 1 if c.anchored else 0
        encoder = dataclasses.replace(c.encoder, extra_channels=extra)
        self.hand_stage = DiffusionStage(encoder, c.hand_denoiser, GRASP_DIM, 3 if c.anchored else 0, c.embed_dim)
        self.palm_stage = DiffusionStage(encoder, c.palm_denoiser, 3, 6, c.embed_dim) if c.anchored else None
        self.schedule = NoiseSchedule(c.schedule)
        self.register_buffer("_lower", torch.tensor(c.joint_lower, dtype=torch.float64), persistent=False)
        self.register_buffer("_upper", torch.tensor(c.joint_upper, dtype=torch.float64), persistent=False)

    # --- the normalised targets -------------------------------------------------------------

    def encode_q(self, q: torch.Tensor, origin: torch.Tensor | None) -> torch.Tensor:
        """q (B, 29) -> the hand stage's unit-scale target: position relative to ``origin`` (B, 3)
        (anchored) or absolute (``origin`` None), 6-D rotation, joints mapped to [-1, 1]."""
        lower, upper = self._lower.to(q), self._upper.to(q)
        if origin is None:
            position = q[:, :3] / self.config.position_scale
        else:
            position = (q[:, :3] - origin) / self.config.hand_offset_scale
        joints = 2 * (q[:, 9:] - lower) / (upper - lower) - 1
        return torch.cat([position, q[:, 3:9], joints], dim=-1)

    def decode_q(self, z: torch.Tensor, origin: torch.Tensor | None) -> torch.Tensor:
        """The inverse of `encode_q`, with the rotation re-orthonormalised and the joints clamped
        into their limits."""
        lower, upper = self._lower.to(z), self._upper.to(z)
        if origin is None:
            position = z[:, :3] * self.config.position_scale
        else:
            position = origin + z[:, :3] * self.config.hand_offset_scale
        rotation = matrix_to_rotation_6d(rotation_6d_to_matrix(z[:, 3:9]))
        joints = lower + (z[:, 9:].clamp(-1, 1) + 1) / 2 * (upper - lower)
        return torch.cat([position, rotation, joints], dim=-1)

    # --- training ---------------------------------------------------------------------------

    def loss(self, points: torch.Tensor, scores: torch.Tensor | None, object_index: torch.Tensor,
             q: torch.Tensor, anchor_p: torch.Tensor | None, anchor_n: torch.Tensor | None,
             palm_O: torch.Tensor | None, generator: torch.Generator) -> tuple[torch.Tensor, dict[str, float]]:
        """The x0 MSE of every stage for a batch of grasps q (B, 29) on objects points (O, N, 3)
        with scores (O, N) (anchored); ``object_index`` (B,) picks each grasp's object. Anchored
        only: its anchor point and normal (B, 3) each, and the palm position the hand stage is
        re-centred at (B, 3) (p_OH, or a jittered copy so that the stage tolerates palm error)."""
        c, p_cfg = self.config, self.config.p_cfg
        extra = None if scores is None else scores[..., None]
        terms = {}
        if not c.anchored:
            feature = self.hand_stage.encoder(points, extra)[object_index]
            loss = x0_loss(self.hand_stage.denoiser, self.schedule, self.encode_q(q, None),
                           self.hand_stage.condition(feature, None), generator, p_cfg)
            terms["hand"] = loss.item()
            return loss, terms
        feature = self.palm_stage.encoder(points, extra)[object_index]
        cond = self.palm_stage.condition(feature, torch.cat([anchor_p, anchor_n], dim=-1))
        palm_loss = x0_loss(self.palm_stage.denoiser, self.schedule, (q[:, :3] - anchor_p) / c.palm_offset_scale,
                            cond, generator, p_cfg)
        centroids, local = self.hand_stage.encoder.local(points, extra)
        feature = self.hand_stage.encoder.pool(centroids[object_index], local[object_index], origin=palm_O)
        hand_loss = x0_loss(self.hand_stage.denoiser, self.schedule, self.encode_q(q, palm_O),
                            self.hand_stage.condition(feature, palm_O), generator, p_cfg)
        terms.update(palm=palm_loss.item(), hand=hand_loss.item())
        return palm_loss + hand_loss, terms

    # --- sampling ---------------------------------------------------------------------------

    @torch.no_grad()
    def sample_hand(self, points: torch.Tensor, scores: torch.Tensor | None, palm_O: torch.Tensor | None,
                    count: int, generator: torch.Generator, w_cfg: float | None = None) -> torch.Tensor:
        """The hand stage alone: q (count, 29) for one cloud points (N, 3), scores (N,) (anchored),
        and palm positions palm_O (count, 3) to re-centre at (anchored) or None (unanchored)."""
        c = self.config
        stage = self.hand_stage
        extra = None if scores is None else scores[None, :, None]
        centroids, local = stage.encoder.local(points[None], extra)
        centroids, local = centroids.expand(count, -1, -1), local.expand(count, -1, -1)
        feature = stage.encoder.pool(centroids, local, origin=palm_O)
        cond = stage.condition(feature, palm_O)
        z = sample(stage.denoiser, self.schedule, cond, c.sampling_steps, generator,
                   w_cfg=c.w_cfg if w_cfg is None else w_cfg)
        return self.decode_q(z, palm_O)

    @torch.no_grad()
    def sample(self, points_O, normals_O, scores, num_anchors: int, grasps_per_anchor: int,
               generator: torch.Generator, w_cfg: float | None = None) -> GraspSamples:
        """K·M grasps for one object cloud (N, 3) with normals (N, 3) and Where2Grasp scores (N,)
        (ignored by the unanchored model): K anchors drawn by softmax(beta s), one palm position
        each, M hand configurations per palm. Bad input is a ValueError naming it."""
        K, M = int(num_anchors), int(grasps_per_anchor)
        if K <= 0 or M <= 0:
            raise ValueError(f"GraspDiffusion.sample: num_anchors K = {K} and grasps_per_anchor M = {M} "
                             f"must both be positive")
        param = next(self.parameters())
        points_O, normals_O = check_cloud(points_O, normals_O, "GraspDiffusion.sample")
        points = torch.as_tensor(points_O).to(param.device, param.dtype)
        normals = torch.as_tensor(normals_O).to(param.device, param.dtype)
        c = self.config
        if not c.anchored:
            q = self.sample_hand(self._subsample(points), None, None, K * M, generator, w_cfg)
            return GraspSamples(q, torch.full((K * M,), -1, dtype=torch.long), q[:, :3].clone())
        s = torch.as_tensor(scores, dtype=param.dtype, device=param.device)
        if s.shape != points.shape[:1] or not torch.isfinite(s).all():
            raise ValueError(f"GraspDiffusion.sample: scores must be {points.shape[0]} finite values, "
                             f"got shape {tuple(s.shape)}")
        anchors = sample_anchors(s, c.beta, K, generator, replacement=K > len(s)).to(param.device)
        keep = self._subsample_index(points)
        cloud, cloud_s = points[keep], s[keep]
        feature = self.palm_stage.encoder(cloud[None], cloud_s[None, :, None]).expand(K, -1)
        anchor_p, anchor_n = points[anchors], torch.nn.functional.normalize(normals[anchors], dim=-1)
        cond = self.palm_stage.condition(feature, torch.cat([anchor_p, anchor_n], dim=-1))
        offset = sample(self.palm_stage.denoiser, self.schedule, cond, c.sampling_steps, generator,
                        w_cfg=c.w_cfg if w_cfg is None else w_cfg)
        palm = (anchor_p + offset * c.palm_offset_scale).repeat_interleave(M, dim=0)
        q = self.sample_hand(cloud, cloud_s, palm, K * M, generator, w_cfg)
        return GraspSamples(q, anchors.repeat_interleave(M), palm)

    @torch.no_grad()
    def object_feature(self, points_O) -> torch.Tensor:
        """The frozen cloud feature c_P (feature_dim,) of an unanchored model's encoder (which
        reads points only) for one cloud (N, 3) in O: an object descriptor for other models."""
        if self.config.anchored:
            raise ValueError("GraspDiffusion.object_feature: the anchored model's encoders also read Where2Grasp "
                             "scores; use the unanchored model")
        param = next(self.parameters())
        points = check_points(points_O, "GraspDiffusion.object_feature points")[0].to(param.device, param.dtype)
        return self.hand_stage.encoder(self._subsample(points)[None])[0]

    def _subsample_index(self, points: torch.Tensor) -> torch.Tensor:
        """The ``num_points`` the encoders see: a farthest-point sample, or of a smaller cloud
        (a small object far from the camera) every point, repeated in turn up to that number."""
        n = self.config.num_points
        if len(points) < n:
            return repeated_index(len(points), n, points.device)
        return farthest_point_sample(points[None], n)[0]

    def _subsample(self, points: torch.Tensor) -> torch.Tensor:
        return points[self._subsample_index(points)]

