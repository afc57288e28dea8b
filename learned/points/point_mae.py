"""Point-MAE (Pang et al. 2022): FPS/KNN point groups, mini-PointNet tokens, positional
embedding, transformer encoder; and the masked-autoencoder pretraining head (Chamfer loss).

Module names follow the public Point-MAE code (`encoder.first_conv`, `pos_embed`,
`blocks.blocks.<i>.attn.qkv`, `norm`, ...) so that its ShapeNet checkpoints map one to one
(`learned.where2grasp.model.load_point_mae_checkpoint`); `PointMAEConfig.shapenet()` is that layout.
"""

from dataclasses import dataclass

import torch
from torch import nn

from learned.points.ops import chamfer_l2, gather_points, group


@dataclass
class PointMAEConfig:
    """Encoder sizes. Points are multiplied by `input_scale` (metres -> decimetres) before grouping."""

    num_groups: int = 64
    group_size: int = 32
    width: int = 128  # trans_dim = encoder_dims
    depth: int = 4
    heads: int = 4
    mlp_ratio: float = 4.0
    token_hidden: tuple[int, int, int] = (64, 128, 256)  # mini-PointNet widths (Point-MAE: 128, 256, 512)
    input_scale: float = 10.0

    @classmethod
    def shapenet(cls) -> "PointMAEConfig":
        """The public Point-MAE ShapeNet encoder: 12 blocks of width 384, 6 heads."""
        return cls(width=384, depth=12, heads=6, token_hidden=(128, 256, 512), input_scale=1.0)


class Encoder(nn.Module):
    """Mini-PointNet: a token (B, G, C) from each group (B, G, k, 3)."""

    def __init__(self, encoder_channel: int, hidden: tuple[int, int, int] = (128, 256, 512)):
        super().__init__()
        h1, h2, h3 = hidden
        self.first_conv = nn.Sequential(nn.Conv1d(3, h1, 1), nn.BatchNorm1d(h1), nn.ReLU(inplace=True),
                                        nn.Conv1d(h1, h2, 1))
        self.second_conv = nn.Sequential(nn.Conv1d(2 * h2, h3, 1), nn.BatchNorm1d(h3), nn.ReLU(inplace=True),
                                         nn.Conv1d(h3, encoder_channel, 1))

    def forward(self, groups: torch.Tensor) -> torch.Tensor:
        B, G, k, _ = groups.shape
        x = _pointwise(self.first_conv, groups.reshape(B * G, k, 3))  # (BG, k, h2)
        x = torch.cat([x.max(dim=1, keepdim=True).values.expand(-1, k, -1), x], dim=-1)
        return _pointwise(self.second_conv, x).max(dim=1).values.reshape(B, G, -1)


def _pointwise(seq: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """The Conv1d(k=1)/BatchNorm1d/ReLU stack applied to points as rows (BG, k, C): the same
    function as on (BG, C, k), computed with matrix products (faster on CPU)."""
    shape = x.shape[:-1]
    x = x.reshape(-1, x.shape[-1])
    for layer in seq:
        if isinstance(layer, nn.Conv1d):
            x = nn.functional.linear(x, layer.weight[:, :, 0], layer.bias)
        else:
            x = layer(x)
    return x.reshape(*shape, -1)


class Mlp(nn.Module):
    def __init__(self, dim: int, hidden: int):
        super().__init__()
        self.fc1, self.act, self.fc2 = nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, dim)

    def forward(self, x):
        return self.fc2(self.act(self.fc1(x)))


class Attention(nn.Module):
    def __init__(self, dim: int, heads: int):
        super().__init__()
        if dim % heads:
            raise ValueError(f"Attention: width {dim} is not divisible by {heads} heads")
        self.heads = heads
        self.qkv = nn.Linear(dim, 3 * dim, bias=False)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x):
        B, T, C = x.shape
        q, k, v = self.qkv(x).reshape(B, T, 3, self.heads, C // self.heads).permute(2, 0, 3, 1, 4)
        y = nn.functional.scaled_dot_product_attention(q, k, v)
        return self.proj(y.transpose(1, 2).reshape(B, T, C))


class Block(nn.Module):
    def __init__(self, dim: int, heads: int, mlp_ratio: float):
        super().__init__()
        self.norm1, self.attn = nn.LayerNorm(dim), Attention(dim, heads)
        self.norm2, self.mlp = nn.LayerNorm(dim), Mlp(dim, int(dim * mlp_ratio))

    def forward(self, x):
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class TransformerEncoder(nn.Module):
    """Blocks with the positional embedding added before each (as Point-MAE does)."""

    def __init__(self, dim: int, depth: int, heads: int, mlp_ratio: float):
        super().__init__()
        self.blocks = nn.ModuleList([Block(dim, heads, mlp_ratio) for _ in range(depth)])

    def forward(self, x, pos):
        for block in self.blocks:
            x = block(x + pos)
        return x


def _pos_embed(width: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(3, 128), nn.GELU(), nn.Linear(128, width))


class PointMAEEncoder(nn.Module):
    """Points (B, N, 3) in metres -> tokens (B, G, C) and group centres (B, G, 3) in metres."""

    def __init__(self, config: PointMAEConfig):
        super().__init__()
        self.config = config
        self.encoder = Encoder(config.width, tuple(config.token_hidden))
        self.pos_embed = _pos_embed(config.width)
        self.blocks = TransformerEncoder(config.width, config.depth, config.heads, config.mlp_ratio)
        self.norm = nn.LayerNorm(config.width)

    def group(self, points: torch.Tensor, generator: torch.Generator | None = None):
        """Scaled centres (B, G, 3) and groups relative to them (B, G, k, 3)."""
        return group(points * self.config.input_scale, self.config.num_groups, self.config.group_size, generator)

    def encode(self, groups: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        return self.norm(self.blocks(self.encoder(groups), self.pos_embed(centres)))

    def forward(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        centres, groups = self.group(points)
        return self.encode(groups, centres), centres / self.config.input_scale


@dataclass
class MAEHeadConfig:
    mask_ratio: float = 0.6
    decoder_depth: int = 2
    decoder_heads: int = 4


class PointMAEPretrainer(nn.Module):
    """Masked-autoencoder pretraining: hide `mask_ratio` of the groups, encode the visible
    tokens, decode all (mask tokens at the hidden centres), reconstruct each hidden group's
    k points from its token; loss = Chamfer-L2 between reconstructed and true hidden groups."""

    def __init__(self, encoder: PointMAEEncoder, head: MAEHeadConfig | None = None):
        super().__init__()
        head = head if head is not None else MAEHeadConfig()
        c = encoder.config
        self.encoder, self.head = encoder, head
        self.mask_token = nn.Parameter(torch.zeros(1, 1, c.width))
        nn.init.trunc_normal_(self.mask_token, std=0.02)
        self.decoder_pos_embed = _pos_embed(c.width)
        self.decoder = TransformerEncoder(c.width, head.decoder_depth, head.decoder_heads, c.mlp_ratio)
        self.decoder_norm = nn.LayerNorm(c.width)
        self.increase_dim = nn.Linear(c.width, 3 * c.group_size)

    def forward(self, points: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """The Chamfer loss of one batch of clouds (B, N, 3); `generator` draws the masks (and FPS starts)."""
        centres, groups = self.encoder.group(points, generator)
        B, G, k, _ = groups.shape
        num_masked = max(1, min(G - 1, int(round(self.head.mask_ratio * G))))
        noise = torch.rand(B, G, generator=generator, device=generator.device if generator else None).to(points.device)
        order = noise.argsort(dim=1)
        visible, masked = order[:, num_masked:], order[:, :num_masked]
        enc = self.encoder
        x_vis = enc.encoder(gather_points(groups.reshape(B, G, -1), visible).reshape(B, -1, k, 3))
        c_vis, c_mask = gather_points(centres, visible), gather_points(centres, masked)
        x_vis = enc.norm(enc.blocks(x_vis, enc.pos_embed(c_vis)))
        x = torch.cat([x_vis, self.mask_token.expand(B, num_masked, -1)], dim=1)
        pos = self.decoder_pos_embed(torch.cat([c_vis, c_mask], dim=1))
        x = self.decoder_norm(self.decoder(x, pos))[:, -num_masked:]
        rebuilt = self.increase_dim(x).reshape(B * num_masked, k, 3)
        truth = gather_points(groups.reshape(B, G, -1), masked).reshape(B * num_masked, k, 3)
        return chamfer_l2(rebuilt, truth)
