"""Feature-wise layers and per-cloud pooling on sparse tensors."""

from __future__ import annotations

import torch
from torch import nn

from clpr.models.norm import DistBatchNorm1d
from clpr.models.sparse.coords import SparseTensor


class SparseBatchNorm(DistBatchNorm1d):
    def forward(self, x: SparseTensor) -> SparseTensor:  # type: ignore[override]
        return x.with_feats(super().forward(x.feats))


class SparseReLU(nn.Module):
    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.with_feats(torch.relu(x.feats))


def conv_bn_relu(conv: nn.Module, channels: int) -> nn.Sequential:
    """The ubiquitous conv -> BN -> ReLU block of the sparse backbones."""
    return nn.Sequential(conv, SparseBatchNorm(channels), SparseReLU())


def cat_features(a: SparseTensor, b: SparseTensor) -> SparseTensor:
    if a.stride != b.stride or a.ctx is not b.ctx:
        raise ValueError("can only concatenate features on the same coordinates")
    return a.with_feats(torch.cat([a.feats, b.feats], dim=1))


def segment_sum(values: torch.Tensor, segment: torch.Tensor, num: int) -> torch.Tensor:
    out = values.new_zeros((num,) + values.shape[1:])
    return out.index_add_(0, segment, values)


def global_avg_pool(x: SparseTensor, batch_size: int) -> torch.Tensor:
    counts = torch.bincount(x.batch, minlength=batch_size).clamp_(min=1).to(x.feats.dtype)
    return segment_sum(x.feats, x.batch, batch_size) / counts[:, None]


def global_max_pool(feats: torch.Tensor, segment: torch.Tensor, batch_size: int) -> torch.Tensor:
    out = feats.new_full((batch_size, feats.shape[1]), float("-inf"))
    index = segment[:, None].expand_as(feats)
    return out.scatter_reduce(0, index, feats, reduce="amax", include_self=True)
