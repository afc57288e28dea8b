"""Tactile encoders: a settled signature -> z_t (paper II-D, first half).

What an encoder sees is what a real hand reports: the taxel pressures of the 16 tactile
links (flat, in `TactileLayout` order, N/cm^2) and the 20 joint angles, from which the torch
forward kinematics gives each tactile link's pose X_HL in the palm frame H. Never the
object's surface normals, the contact wrenches or the object pose; the wrenches are only a
pretraining target (`learned.tactile.pretraining`).

- `GraphTactileEncoder`: a token per link, [an MLP per sensor type (palm, phalanx) on its
  log-pressure grid] + [an MLP on X_HL (position and 6-D rotation)] + [a learned link
  embedding]; ``rounds`` of message passing along the hand's kinematic tree (edges from
  `tactile_tree_edges`, derived from `HandSpec`, never typed in); z_t = a linear map of the
  tokens' mean and max.
- `MlpTactileEncoder`, the paper's "MLP encoder" ablation: one MLP on the flattened
  log-pressures and the joint angles; per-link features for the pretraining heads come from a
  linear map of z_t.

Both return `TactileEmbedding` (z_t (B, z_dim) and link features (B, 16, token_dim)) and carry
the pretraining heads (pressure decoders, a wrench head, the SimSiam projector and
predictor), saved with them so a frozen encoder's force alignment can be measured.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from hand_models import HandKinematics, HandSpec, matrix_to_rotation_6d
from hand_models.tactile_layout import TactileLayout
from learned.pretrained import SHIPPED_WEIGHTS, PretrainedModel

POSE_FEATURES = 9  # p_HL (3) and the 6-D rotation of R_HL


def tactile_tree_edges(hand: HandSpec) -> tuple[tuple[int, int], ...]:
    """(parent, child) pairs of indices into ``hand.tactile_links``: each tactile link's nearest
    tactile ancestor in the URDF's tree (links without sensors in between are skipped)."""
    index = {name: i for i, name in enumerate(hand.tactile_links)}
    edges = []
    for child in hand.tactile_links:
        parent = hand.parent_of(child)
        while parent is not None and parent not in index:
            parent = hand.parent_of(parent)
        if parent is not None:
            edges.append((index[parent], index[child]))
    return tuple(edges)


@dataclass
class TactileEncoderConfig:
    """The hand the encoder reads (its tactile links, their grids, the joint names and the tree
    edges, all from `for_hand`) and the sizes."""

    hand: str = ""
    tactile_links: tuple[str, ...] = ()
    grids: tuple[tuple[int, int], ...] = ()
    joint_names: tuple[str, ...] = ()
    edges: tuple[tuple[int, int], ...] = ()
    token_dim: int = 64
    hidden: int = 128
    rounds: int = 3
    z_dim: int = 64
    projector_dim: int = 64
    wrench_scale: tuple[float, ...] = (1.0,) * 6  # per component of [tau, f]: the force head's units
    pressure_offset: float = 1.0  # log(pressure + offset) - log(offset): 0 for an unpressed taxel

    @classmethod
    def for_hand(cls, hand: HandSpec, **sizes) -> TactileEncoderConfig:
        return cls(**sizes).with_hand(hand)

    def with_hand(self, hand: HandSpec) -> TactileEncoderConfig:
        """This config with the hand fields (name, tactile links, grids, joints, tree) of ``hand``."""
        return dataclasses.replace(self, hand=hand.name, tactile_links=tuple(hand.tactile_links),
                                   grids=tuple(TactileLayout.from_hand(hand).grid_shapes),
                                   joint_names=tuple(hand.joint_names), edges=tactile_tree_edges(hand))


@dataclass
class TactileEmbedding:
    """z_t (B, z_dim) and per-link features (B, 16, token_dim)."""

    z: torch.Tensor
    links: torch.Tensor


def mlp(sizes: list[int]) -> nn.Sequential:
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.GELU()]
    return nn.Sequential(*layers[:-1])


class TactileEncoder(PretrainedModel):
    """The base of both encoders: input checks, forward kinematics, pretraining heads.

    ``embed(pressure (B, T), joint_angles (B, 20), masked (B, 16) bool or None)`` -> z_t; the
    masked links' pressures are hidden from the encoder (masked autoencoding). ``hand``
    (default: the packaged hand) must have the tactile links, grids and joints of the config.
    """

    config_class = TactileEncoderConfig

    def __init__(self, config: TactileEncoderConfig, hand: HandSpec | None = None):
        super().__init__()
        self.config = config
        hand = hand if hand is not None else HandSpec.load()
        check_hand(config, hand)
        self.kinematics = HandKinematics(hand, dtype=torch.float32)
        self._tactile_rows = [hand.link_names.index(name) for name in config.tactile_links]
        self.sizes = [r * c for r, c in config.grids]
        self.num_taxels = sum(self.sizes)
        self.kinds = ["palm" if name == hand.palm_link else "phalanx" for name in config.tactile_links]
        if len({size for kind, size in zip(self.kinds, self.sizes) if kind == "phalanx"}) > 1:
            raise ValueError(f"tactile encoder: every phalanx needs one grid shape, got {config.grids}")
        self.kind_sizes = dict(zip(self.kinds, self.sizes))
        self.register_buffer("taxel_link", torch.repeat_interleave(torch.arange(len(self.sizes)),
                                                                   torch.tensor(self.sizes)), persistent=False)
        d = config.token_dim
        self.pressure_decoder = nn.ModuleDict({k: mlp([d, config.hidden, s]) for k, s in self.kind_sizes.items()})
        self.wrench_head = mlp([d, config.hidden, 6])
        p = config.projector_dim  # SimSiam's projector and predictor, batch-normalised as in its paper
        self.projector = nn.Sequential(nn.Linear(config.z_dim, p), nn.BatchNorm1d(p), nn.GELU(), nn.Linear(p, p),
                                       nn.BatchNorm1d(p))
        self.predictor = nn.Sequential(nn.Linear(p, p // 2), nn.BatchNorm1d(p // 2), nn.GELU(), nn.Linear(p // 2, p))

    def check_input(self, pressure, joint_angles) -> tuple[torch.Tensor, torch.Tensor]:
        """(pressure (B, T), joint angles (B, 20)) as float tensors; ValueError naming the input
        and the problem (shape, NaN or infinite values, negative pressure)."""
        pressure = torch.as_tensor(pressure, dtype=torch.float32)
        joint_angles = torch.as_tensor(joint_angles, dtype=torch.float32)
        pressure = pressure[None] if pressure.ndim == 1 else pressure
        joint_angles = joint_angles[None] if joint_angles.ndim == 1 else joint_angles
        n = len(self.config.joint_names)
        if pressure.ndim != 2 or pressure.shape[1] != self.num_taxels:
            raise ValueError(f"tactile signature: pressure must have {self.num_taxels} taxels per signature "
                             f"(shape (B, {self.num_taxels})), got shape {tuple(pressure.shape)}")
        if joint_angles.shape != (len(pressure), n):
            raise ValueError(f"tactile signature: joint_angles must have shape ({len(pressure)}, {n}), "
                             f"got {tuple(joint_angles.shape)}")
        for name, values in (("pressure", pressure), ("joint_angles", joint_angles)):
            bad = ~torch.isfinite(values)
            if bad.any():
                rows = torch.nonzero(bad.any(dim=1)).flatten().tolist()
                raise ValueError(f"tactile signature: {name} has {int(bad.sum())} NaN or infinite values "
                                 f"(signatures {rows[:5]})")
        if (pressure < 0).any():
            raise ValueError(f"tactile signature: pressure has {int((pressure < 0).sum())} negative values")
        device = self.wrench_head[0].weight.device
        return pressure.to(device), joint_angles.to(device)

    def log_pressure(self, pressure: torch.Tensor) -> torch.Tensor:
        """The encoders' pressure scale, also the reconstruction target: 0 for an unpressed taxel."""
        offset = self.config.pressure_offset
        return torch.log(pressure + offset) - float(np.log(offset))

    def link_grids(self, values: torch.Tensor) -> list[torch.Tensor]:
        """(B, T) -> per link (B, rows * cols), in tactile-link order."""
        return list(torch.split(values, self.sizes, dim=-1))

    def link_pose_features(self, joint_angles: torch.Tensor) -> torch.Tensor:
        """(B, 16, 9): each tactile link's X_HL by forward kinematics, position and 6-D rotation."""
        eye = torch.eye(4, dtype=joint_angles.dtype, device=joint_angles.device).expand(len(joint_angles), 4, 4)
        X_HL = self.kinematics.link_poses(eye, joint_angles)[:, self._tactile_rows]
        return torch.cat([X_HL[..., :3, 3] / 0.1, matrix_to_rotation_6d(X_HL[..., :3, :3])], dim=-1)

    def embed(self, pressure, joint_angles, masked: torch.Tensor | None = None) -> TactileEmbedding:
        pressure, joint_angles = self.check_input(pressure, joint_angles)
        if masked is None:
            masked = torch.zeros(len(pressure), len(self.sizes), dtype=torch.bool, device=pressure.device)
        elif masked.shape != (len(pressure), len(self.sizes)):
            raise ValueError(f"tactile encoder: masked must have shape ({len(pressure)}, {len(self.sizes)}), "
                             f"got {tuple(masked.shape)}")
        return self._embed(self.log_pressure(pressure), joint_angles, masked.to(pressure.device))

    def forward(self, pressure, joint_angles) -> torch.Tensor:
        """z_t (B, z_dim)."""
        return self.embed(pressure, joint_angles).z

    def encode(self, signature) -> torch.Tensor:
        """z_t (B, z_dim) of stored signatures: a mapping with ``pressure`` and ``joint_angles``
        (a dataset item, ``TactileSignature.arrays()``, or batches of them). Nothing else in
        it is read: normals, wrenches and object poses exist only in simulation."""
        missing = [k for k in ("pressure", "joint_angles") if k not in signature]
        if missing:
            raise ValueError(f"tactile signature: missing {missing} (it has {sorted(signature)})")
        return self(signature["pressure"], signature["joint_angles"])

    def decode_pressure(self, links: torch.Tensor) -> torch.Tensor:
        """Reconstructed log-pressures (B, T) from link features (B, 16, d)."""
        return torch.cat([self.pressure_decoder[kind](links[:, i]) for i, kind in enumerate(self.kinds)], dim=-1)

    def predict_wrenches(self, links: torch.Tensor) -> torch.Tensor:
        """Predicted contact wrenches (B, 16, 6) in N·m and N, rows [tau, f]."""
        return self.wrench_head(links) * torch.tensor(self.config.wrench_scale, device=links.device)

    def _embed(self, log_pressure: torch.Tensor, joint_angles: torch.Tensor, masked: torch.Tensor) -> TactileEmbedding:
        """The encoder proper, on checked inputs: log-pressures (B, T), joint angles (B, 20) and
        the links whose pressures it must not see (B, 16)."""
        raise NotImplementedError


def check_hand(config: TactileEncoderConfig, hand: HandSpec) -> None:
    """ValueError naming what differs between the hand an encoder was made for and ``hand``."""
    found = TactileEncoderConfig.for_hand(hand)
    what = {"tactile_links": "tactile link names", "grids": "taxel grids", "joint_names": "joint names",
            "edges": "kinematic tree"}
    differ = [label for key, label in what.items() if tuple(map(_plain, getattr(config, key)))
              != tuple(map(_plain, getattr(found, key)))]
    if differ:
        raise ValueError(f"tactile encoder for hand '{config.hand}' ({', '.join(config.tactile_links[:3])}, ...): "
                         f"hand '{hand.name}' differs in its {', '.join(differ)}")


def _plain(value):
    return tuple(value) if isinstance(value, (list, tuple)) else value


class GraphTactileEncoder(TactileEncoder):
    """Link tokens with message passing along the kinematic tree (see the module doc)."""

    model_name = "tactile-graph-encoder"
    default_weights = SHIPPED_WEIGHTS / "tactile_graph_encoder"

    def __init__(self, config: TactileEncoderConfig, hand: HandSpec | None = None):
        super().__init__(config, hand)
        d, h = config.token_dim, config.hidden
        self.taxel_mlp = nn.ModuleDict({k: mlp([s, h, d]) for k, s in self.kind_sizes.items()})
        self.pose_mlp = mlp([POSE_FEATURES, h, d])
        self.link_embedding = nn.Parameter(0.02 * torch.randn(len(self.sizes), d))
        self.mask_token = nn.Parameter(torch.zeros(d))
        adjacency = torch.zeros(len(self.sizes), len(self.sizes))
        for parent, child in config.edges:
            adjacency[parent, child] = adjacency[child, parent] = 1.0
        self.register_buffer("adjacency", adjacency / adjacency.sum(1, keepdim=True).clamp(min=1), persistent=False)
        self.message = nn.ModuleList([nn.Linear(d, d) for _ in range(config.rounds)])
        self.update = nn.ModuleList([mlp([2 * d, h, d]) for _ in range(config.rounds)])
        self.norms = nn.ModuleList([nn.LayerNorm(d) for _ in range(config.rounds)])
        self.readout = nn.Linear(2 * d, config.z_dim)

    def _embed(self, log_pressure, joint_angles, masked) -> TactileEmbedding:
        grids = self.link_grids(log_pressure)
        taxel = torch.stack([self.taxel_mlp[kind](g) for kind, g in zip(self.kinds, grids)], dim=1)
        taxel = torch.where(masked[..., None], self.mask_token, taxel)
        h = taxel + self.pose_mlp(self.link_pose_features(joint_angles)) + self.link_embedding
        for message, update, norm in zip(self.message, self.update, self.norms):
            m = self.adjacency @ message(h)
            h = norm(h + update(torch.cat([h, m], dim=-1)))
        z = self.readout(torch.cat([h.mean(dim=1), h.amax(dim=1)], dim=-1))
        return TactileEmbedding(z, h)


class MlpTactileEncoder(TactileEncoder):
    """One MLP on the flattened log-pressures, the joint angles and which links are masked
    (all zero outside pretraining): the ablation's plain encoder."""

    model_name = "tactile-mlp-encoder"
    default_weights = SHIPPED_WEIGHTS / "tactile_mlp_encoder"

    def __init__(self, config: TactileEncoderConfig, hand: HandSpec | None = None):
        super().__init__(config, hand)
        h, n_links = config.hidden, len(self.sizes)
        self.body = mlp([self.num_taxels + len(config.joint_names) + n_links, 2 * h, h, config.z_dim])
        self.to_links = nn.Linear(config.z_dim, n_links * config.token_dim)

    def _embed(self, log_pressure, joint_angles, masked) -> TactileEmbedding:
        log_pressure = torch.where(masked[:, self.taxel_link], 0.0, log_pressure)
        z = self.body(torch.cat([log_pressure, joint_angles, masked.float()], dim=-1))
        return TactileEmbedding(z, self.to_links(z).reshape(len(z), len(self.sizes), self.config.token_dim))


ENCODERS = {"graph": GraphTactileEncoder, "mlp": MlpTactileEncoder}
