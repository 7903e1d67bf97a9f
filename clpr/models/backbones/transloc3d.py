"""TransLoc3D (Xu et al., 2023) rebuilt on clpr's sparse convolution.

Sparse stem (k5 s1 then k2 s2, 64 channels) -> adaptive receptive-field module (parallel k1/k3/k5
submanifold branches mixed by per-cloud, per-channel attention, SKNet-style) -> a 6-layer
external-attention transformer (learned memories of [256, 128, 128, 64, 64, 64] slots, 2 heads,
double normalisation) -> linear to 512 -> NetVLAD (64 clusters, gating) -> 256-d.

Differences from the released code (MinkowskiEngine 0.4.3): the ARFM branch set and its mixing
follow the paper's description rather than line-by-line code, the attention's softmax over points
is taken per cloud (segment softmax) so no padding is needed, and layer norm is used in the
transformer blocks. These are stated so the parameter count is not mistaken for the original's.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from clpr.models.heads import NetVLAD
from clpr.models.output import ModelOutput
from clpr.models.precision import autocast_forward
from clpr.models.sparse import (
    SparseConv3d,
    SparseTensor,
    conv_bn_relu,
    global_avg_pool,
    quantize,
)
from clpr.models.sparse.layers import segment_sum
from clpr.registry import register


class AdaptiveReceptiveField(nn.Module):
    def __init__(self, channels: int, kernels: tuple[int, ...] = (1, 3, 5), reduction: int = 4):
        super().__init__()
        self.branches = nn.ModuleList(
            [conv_bn_relu(SparseConv3d(channels, channels, k), channels) for k in kernels]
        )
        hidden = max(channels // reduction, 8)
        self.squeeze = nn.Sequential(nn.Linear(channels, hidden), nn.ReLU(True))
        self.select = nn.Linear(hidden, channels * len(kernels))

    def forward(self, x: SparseTensor) -> SparseTensor:
        outs = [b(x) for b in self.branches]
        batch_size = int(x.batch.max()) + 1
        summary = global_avg_pool(outs[0].with_feats(sum(o.feats for o in outs)), batch_size)
        logits = self.select(self.squeeze(summary)).reshape(batch_size, len(outs), -1)
        weights = torch.softmax(logits, dim=1).index_select(0, x.batch)  # (N, branches, C)
        mixed = sum(weights[:, i] * o.feats for i, o in enumerate(outs))
        return x.with_feats(mixed)


def segment_softmax(logits: torch.Tensor, segment: torch.Tensor, num: int) -> torch.Tensor:
    """Softmax over the rows of each segment (the points of each cloud), per column."""
    index = segment[:, None].expand_as(logits)
    peak = logits.new_full((num, logits.shape[1]), float("-inf"))
    peak = peak.scatter_reduce(0, index, logits, reduce="amax", include_self=True)
    e = torch.exp(logits - peak.index_select(0, segment))
    return e / segment_sum(e, segment, num).index_select(0, segment)


class ExternalAttention(nn.Module):
    """Attention to S learned memory slots: softmax over a cloud's points, then L1 over slots."""

    def __init__(self, dim: int, slots: int, heads: int) -> None:
        super().__init__()
        self.heads, self.head_dim = heads, dim // heads
        self.query = nn.Linear(dim, dim)
        self.memory_k = nn.Linear(self.head_dim, slots, bias=False)
        self.memory_v = nn.Linear(slots, self.head_dim, bias=False)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor, segment: torch.Tensor, num: int) -> torch.Tensor:
        n = len(x)
        q = self.query(x).reshape(n, self.heads, self.head_dim)
        attn = self.memory_k(q)  # (N, H, S)
        attn = segment_softmax(attn.reshape(n, -1), segment, num).reshape(attn.shape)
        attn = attn / attn.sum(dim=2, keepdim=True).clamp(min=1e-9)
        return self.proj(self.memory_v(attn).reshape(n, -1))


class TransformerLayer(nn.Module):
    def __init__(self, dim: int, slots: int, heads: int) -> None:
        super().__init__()
        self.attn, self.norm1 = ExternalAttention(dim, slots, heads), nn.LayerNorm(dim)
        self.ffn = nn.Sequential(nn.Linear(dim, 2 * dim), nn.ReLU(True), nn.Linear(2 * dim, dim))
        self.norm2 = nn.LayerNorm(dim)

    def forward(self, x: torch.Tensor, segment: torch.Tensor, num: int) -> torch.Tensor:
        x = self.norm1(x + self.attn(x, segment, num))
        return self.norm2(x + self.ffn(x))


class TransLoc3D(nn.Module):
    def __init__(self, p: "TransLoc3DParams") -> None:
        super().__init__()
        c = p.stem_channels
        self.voxel_size = p.voxel_size
        self.stem = nn.Sequential(
            conv_bn_relu(SparseConv3d(1, c, 5), c), conv_bn_relu(SparseConv3d(c, c, 2, stride=2), c)
        )
        self.arfm = AdaptiveReceptiveField(c)
        self.embed = nn.Linear(c, p.model_dim)
        self.layers = nn.ModuleList([TransformerLayer(p.model_dim, s, p.heads) for s in p.slots])
        self.expand = nn.Sequential(nn.Linear(p.model_dim, p.vlad_input), nn.ReLU(True))
        self.netvlad = NetVLAD(p.vlad_input, p.clusters, p.output_dim, gating=True)

    @autocast_forward
    def forward(self, clouds: torch.Tensor) -> ModelOutput:
        b = len(clouds)
        x = self.arfm(self.stem(quantize(clouds, self.voxel_size).tensor))
        segment = x.batch
        h = self.embed(x.feats)
        for layer in self.layers:
            h = layer(h, segment, b)
        return ModelOutput(self.netvlad(self.expand(h), segment, b))


@register("backbones", "transloc3d")
@dataclass
class TransLoc3DParams:
    stem_channels: int = 64
    model_dim: int = 256
    slots: tuple[int, ...] = (256, 128, 128, 64, 64, 64)
    heads: int = 2
    vlad_input: int = 512
    clusters: int = 64
    output_dim: int = 256
    voxel_size: float = 0.01

    def build(self) -> nn.Module:
        return TransLoc3D(self)
