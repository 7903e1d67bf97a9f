"""Point <-> voxel transfers of SPVCNN (torchsparse's ``initial_voxelize``, ``point_to_voxel``,
``voxel_to_point`` with trilinear weights), in pure PyTorch on a ``CoordinateContext``."""

from __future__ import annotations

import warnings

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


class _FixedMatmul(torch.autograd.Function):
    """``matrix @ feats`` for a constant sparse matrix; the backward multiplies by its transpose,
    built once per matrix on first use (the teacher, which has no backward, never builds it)."""

    @staticmethod
    def forward(ctx, feats: torch.Tensor, sparse: "_Interpolation") -> torch.Tensor:
        ctx.sparse, ctx.dtype = sparse, feats.dtype
        acc = torch.promote_types(feats.dtype, torch.float32)
        with torch.autocast(feats.device.type, enabled=False):
            return sparse.product(feats.to(acc))

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        acc = torch.promote_types(grad.dtype, torch.float32)
        return ctx.sparse.transposed_product(grad.to(acc)).to(ctx.dtype), None


class _Interpolation:
    """The (points x voxels) trilinear weights as a CSR matrix: MKL's sparse product is 7x faster
    than gathering (P, 8, C) corner features and 10x in the backward (measured, C = 81)."""

    def __init__(self, matrix: torch.Tensor) -> None:
        self.matrix, self._transposed = matrix, None

    def product(self, feats: torch.Tensor) -> torch.Tensor:
        return self.matrix.to(feats.dtype) @ feats

    def transposed_product(self, grad: torch.Tensor) -> torch.Tensor:
        if self._transposed is None:
            self._transposed = self.matrix.t().to_sparse_csr()
        return self._transposed.to(grad.dtype) @ grad


def _interpolation(x: SparseTensor, points: torch.Tensor) -> _Interpolation:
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
    rows = torch.arange(0, 8 * len(points) + 1, 8, device=points.device)
    with warnings.catch_warnings():  # "CSR support is in beta": products used here are tested
        warnings.simplefilter("ignore", UserWarning)
        matrix = torch.sparse_csr_tensor(
            rows,
            torch.stack(indices, dim=1).reshape(-1),
            w.reshape(-1).float(),
            size=(len(points), len(x.coords)),
            check_invariants=False,
        )
    return _Interpolation(matrix)


def voxel_to_point(x: SparseTensor, points: torch.Tensor) -> torch.Tensor:
    """Trilinear interpolation of voxel features at the points, over the 8 surrounding voxel
    centres that exist (weights of missing ones are dropped and the rest renormalised). fp32
    out (MKL's sparse product has no bf16); the matrix is cached per stride on the context."""
    key = ("voxel_to_point", x.stride)
    if key not in x.ctx.cache:
        x.ctx.cache[key] = _interpolation(x, points)
    return _FixedMatmul.apply(x.feats, x.ctx.cache[key])
