"""Sparse convolutions: gather -> matmul -> scatter per kernel offset, with a custom backward;
a submanifold convolution with few input channels (a single-channel stem) as one matmul over its
voxels' gathered neighbour features instead.

The backward recomputes the gathers instead of saving them, so memory is that of the features,
not kernel-volume times larger (plain autograd over ``index_select`` would keep every gather).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from clpr.models.sparse.coords import KernelMap, SparseTensor

# a submanifold convolution with at most this many (kernel offset, input channel) columns runs as
# one matmul over gathered columns (_ColumnsMatmul); wider ones gather and scatter per offset
COLUMNS_LIMIT = 128


class _GatherMatmulScatter(torch.autograd.Function):
    """``compute`` is the matmul dtype (bf16 under autocast); gathers and matmuls run in it, the
    scatter-adds accumulate in fp32 (or the features' wider dtype): bf16 ``index_add_`` is 3x
    slower than fp32 on CPU (measured) and would round every partial sum."""

    @staticmethod
    def forward(ctx, feats, weight, kmap: KernelMap, compute: torch.dtype) -> torch.Tensor:
        acc = torch.promote_types(feats.dtype, torch.float32)
        low_feats, low_weight = feats.to(compute), weight.to(compute)
        out = feats.new_zeros((kmap.num_out, weight.shape[2]), dtype=acc)
        for k, (in_idx, out_idx) in enumerate(kmap.pairs):
            if in_idx is None:  # identity offset (submanifold centre): one dense matmul
                out.add_((low_feats @ low_weight[k]).to(acc))
            elif len(in_idx):
                part = low_feats.index_select(0, in_idx) @ low_weight[k]
                out.index_add_(0, out_idx, part.to(acc))
        ctx.save_for_backward(low_feats, low_weight)
        ctx.kmap, ctx.acc = kmap, acc
        return out

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):
        feats, weight = ctx.saved_tensors
        grad_out = grad_out.to(feats.dtype).contiguous()
        grad_feats = None
        if ctx.needs_input_grad[0]:
            grad_feats = feats.new_zeros(feats.shape, dtype=ctx.acc)
        grad_weight = weight.new_zeros(weight.shape, dtype=ctx.acc)
        for k, (in_idx, out_idx) in enumerate(ctx.kmap.pairs):
            if in_idx is None:
                grad_weight[k] = feats.T @ grad_out
                if grad_feats is not None:
                    grad_feats.add_((grad_out @ weight[k].T).to(ctx.acc))
            elif len(in_idx):
                g = grad_out.index_select(0, out_idx)
                grad_weight[k] = feats.index_select(0, in_idx).T @ g
                if grad_feats is not None:
                    grad_feats.index_add_(0, in_idx, (g @ weight[k].T).to(ctx.acc))
        return grad_feats, grad_weight, None, None


class _ColumnsMatmul(torch.autograd.Function):
    """A submanifold convolution with few input channels as one matmul: each voxel's neighbours'
    features side by side (``(N, k^3 C_in)``, zeros where absent) times the flattened weight.
    For MinkLoc3D's and TransLoc3D's single-channel 5^3 stem, 124 gathers, skinny matmuls and
    scatters per batch become one gather and one matmul (measured in docs/benchmarks.md). The
    columns are recomputed in backward, not saved."""

    @staticmethod
    def forward(ctx, feats, weight, table, compute: torch.dtype) -> torch.Tensor:
        acc = torch.promote_types(feats.dtype, torch.float32)
        low_weight = weight.to(compute).reshape(-1, weight.shape[2])
        out = (_columns(feats.to(compute), table) @ low_weight).to(acc)
        ctx.save_for_backward(feats, weight, table)
        ctx.compute, ctx.acc = compute, acc
        return out

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):
        feats, weight, table = ctx.saved_tensors
        kernel, channels, outputs = weight.shape
        low_weight = weight.to(ctx.compute).reshape(-1, outputs)
        grad_out = grad_out.to(ctx.compute).contiguous()
        columns = _columns(feats.to(ctx.compute), table)
        grad_weight = (columns.T @ grad_out).reshape(weight.shape).to(weight.dtype)
        grad_feats = None
        if ctx.needs_input_grad[0]:
            n = len(feats)
            grad_columns = (grad_out @ low_weight.T).reshape(n, kernel, channels)
            grad_columns = grad_columns.transpose(0, 1).reshape(kernel * n, channels)
            padded = feats.new_zeros((n + 1, channels), dtype=ctx.acc)  # row n: absent ones
            index = _scatter_index(table, channels)
            _flat(padded).index_add_(0, index, _flat(grad_columns.to(ctx.acc)))
            grad_feats = padded[:n].to(feats.dtype)
        return grad_feats, grad_weight, None, None


def _columns(feats: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
    """(N, k^3 C) neighbours' features by offset; ``table`` is (k^3, N), N where absent."""
    n, channels = feats.shape
    padded = torch.cat([feats, feats.new_zeros(1, channels)])
    gathered = _flat(padded).index_select(0, table.view(-1)).view(len(table), n, channels)
    return gathered.transpose(0, 1).reshape(n, -1)  # a view when C = 1


def _scatter_index(table: torch.Tensor, channels: int) -> torch.Tensor:
    """The table as ``index_add_``'s index: int64 for rows several channels wide (an int32 index
    there was 5-8x slower on CPU: benchmarks/scatter_index.py), int32 as it is for one channel
    (1-D ``index_add_`` is as fast with either; converting would cost more)."""
    flat = table.view(-1)
    return flat if channels == 1 else flat.long()


def _flat(rows: torch.Tensor) -> torch.Tensor:
    """A one-channel (N, 1) tensor as (N,): gathers and index_add_ over 1-D tensors were 2x and
    17x faster than over rows one value wide (measured); wider rows stay rows."""
    return rows.view(-1) if rows.shape[1] == 1 else rows


def columns_conv(feats: torch.Tensor, weight: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
    """``sparse_conv`` through ``_ColumnsMatmul`` (same autocast rule)."""
    return _without_autocast(_ColumnsMatmul, feats, weight, table)


def sparse_conv(feats: torch.Tensor, weight: torch.Tensor, kmap: KernelMap) -> torch.Tensor:
    """Under autocast the gathers and matmuls run in the autocast dtype, as a dense convolution's
    would (the output stays in the features' dtype, see ``_GatherMatmulScatter``)."""
    return _without_autocast(_GatherMatmulScatter, feats, weight, kmap)


def _without_autocast(function, feats, weight, maps) -> torch.Tensor:
    """``function`` applied with autocast's dtype passed in and autocast itself off, so nothing
    is re-cast per offset."""
    device_type = feats.device.type
    compute = feats.dtype
    if torch.is_autocast_enabled(device_type):
        compute = torch.get_autocast_dtype(device_type)
    with torch.autocast(device_type, enabled=False):
        return function.apply(feats, weight, maps, compute)


class SparseConv3d(nn.Module):
    """Submanifold conv (stride 1, odd kernel: output on the input's coordinates) or the strided
    k=2, s=2 down-sampling conv of MinkLoc3D / SPVCNN. Weight: (kernel volume, C_in, C_out),
    offset index ((dx * k) + dy) * k + dz, i.e. ``conv3d.weight.permute(2, 3, 4, 1, 0)``."""

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int = 3,
        stride: int = 1,
        bias: bool = False,
    ) -> None:
        super().__init__()
        if stride == 1 and kernel_size % 2 == 0:
            raise ValueError("submanifold convolution needs an odd kernel size")
        if stride != 1 and (stride, kernel_size) != (2, 2):
            raise ValueError("strided sparse convolution supports kernel_size=2, stride=2")
        self.kernel_size, self.stride = kernel_size, stride
        self.weight = nn.Parameter(torch.empty(kernel_size**3, in_channels, out_channels))
        self.bias = nn.Parameter(torch.zeros(out_channels)) if bias else None
        bound = 1.0 / math.sqrt(in_channels * kernel_size**3)  # as nn.Conv3d's default scale
        nn.init.uniform_(self.weight, -bound * math.sqrt(3), bound * math.sqrt(3))

    def forward(self, x: SparseTensor) -> SparseTensor:
        kernel, channels = self.weight.shape[:2]
        if self.stride != 1:
            kmap = x.ctx.strided_map(x.stride)
            out, stride = sparse_conv(x.feats, self.weight, kmap), 2 * x.stride
        elif kernel > 1 and kernel * channels <= COLUMNS_LIMIT:
            table = x.ctx.neighbour_table(x.stride, self.kernel_size)
            out, stride = columns_conv(x.feats, self.weight, table), x.stride
        else:
            kmap = x.ctx.kernel_map(x.stride, self.kernel_size)
            out, stride = sparse_conv(x.feats, self.weight, kmap), x.stride
        if self.bias is not None:
            out = out + self.bias
        return SparseTensor(out, stride, x.ctx)

    def extra_repr(self) -> str:
        return (
            f"{self.weight.shape[1]}, {self.weight.shape[2]}, kernel_size={self.kernel_size}, "
            f"stride={self.stride}"
        )


class SparseConvTranspose3d(nn.Module):
    """k=2, s=2 transposed conv onto the existing finer coordinates (MinkowskiEngine semantics).
    Weight (8, C_in, C_out) = ``conv_transpose3d.weight.permute(2, 3, 4, 0, 1)``."""

    def __init__(self, in_channels: int, out_channels: int, bias: bool = False) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(8, in_channels, out_channels))
        self.bias = nn.Parameter(torch.zeros(out_channels)) if bias else None
        bound = 1.0 / math.sqrt(in_channels * 8)
        nn.init.uniform_(self.weight, -bound * math.sqrt(3), bound * math.sqrt(3))

    def forward(self, x: SparseTensor) -> SparseTensor:
        if x.stride % 2:
            raise ValueError(f"cannot up-sample a tensor at stride {x.stride}")
        fine = x.stride // 2
        out = sparse_conv(x.feats, self.weight, x.ctx.transposed_map(fine))
        if self.bias is not None:
            out = out + self.bias
        return SparseTensor(out, fine, x.ctx)
