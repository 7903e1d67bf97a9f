"""Point <-> voxel transfers of SPVCNN (torchsparse's ``initial_voxelize``, ``point_to_voxel``,
``voxel_to_point`` with trilinear weights), in pure PyTorch on a ``CoordinateContext``."""

from __future__ import annotations

import torch

from clpr.models.sparse.coords import SparseTensor
from clpr.models.sparse.layers import segment_sum

_CORNERS = torch.tensor([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def _voxel_of(points: torch.Tensor, stride: int) -> torch.Tensor:
    """[b, x, y, z] continuous (voxel units) -> integer coords of the stride-s voxel."""
    grid = torch.floor(points[:, 1:] / stride).to(torch.int64) * stride
    return torch.cat([points[:, :1].to(torch.int64), grid], dim=1)


def point_to_voxel(
    x: SparseTensor, points: torch.Tensor, point_feats: torch.Tensor
) -> SparseTensor:
    """Average the features of the points falling in each voxel of ``x`` (its coordinates)."""
    idx = x.ctx.lookup(x.stride, _voxel_of(points, x.stride))
    keep = idx >= 0
    sums = segment_sum(point_feats[keep], idx[keep], len(x.coords))
    counts = torch.bincount(idx[keep], minlength=len(x.coords)).clamp_(min=1)
    return x.with_feats(sums / counts[:, None].to(sums.dtype))


def voxel_to_point(x: SparseTensor, points: torch.Tensor) -> torch.Tensor:
    """Trilinear interpolation of voxel features at the points, over the 8 surrounding voxel
    centres that exist (weights of missing ones are dropped and the rest renormalised)."""
    s = x.stride
    rel = points[:, 1:] / s - 0.5  # voxel centres sit at (i + 0.5) * s
    base = torch.floor(rel)
    frac = rel - base
    weights, indices = [], []
    for corner in _CORNERS:
        c = (base.to(torch.int64) + corner) * s
        idx = x.ctx.lookup(s, torch.cat([points[:, :1].to(torch.int64), c], dim=1))
        w = torch.prod(torch.where(corner.bool(), frac, 1 - frac), dim=1)
        weights.append(torch.where(idx >= 0, w, torch.zeros_like(w)))
        indices.append(idx.clamp(min=0))
    w = torch.stack(weights, dim=1)  # (P, 8)
    w = w / w.sum(dim=1, keepdim=True).clamp(min=1e-8)
    # index_select, not x.feats[idx]: its backward is index_add_, while advanced indexing's is
    # an accumulating index_put_ (28 % of a LoGG3D step, measured).
    flat = torch.stack(indices, dim=1).reshape(-1)
    gathered = x.feats.index_select(0, flat).reshape(len(points), 8, -1)  # (P, 8, C)
    return (gathered * w[:, :, None].to(gathered.dtype)).sum(dim=1)
