"""Global pooling heads: GeM (MinkLoc3D) and NetVLAD with context gating (PointNetVLAD,
TransLoc3D). NetVLAD works on segments (a batch index per point), so clouds of different sizes
share one implementation; PointNetVLAD passes equal-size segments."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from clpr.models.sparse.layers import segment_sum


class GeM(nn.Module):
    """Generalised mean pooling per cloud with a learnable p (MinkLoc3D: p = 3, eps = 1e-6)."""

    def __init__(self, p: float = 3.0, eps: float = 1e-6) -> None:
        super().__init__()
        self.p, self.eps = nn.Parameter(torch.tensor([p])), eps

    def forward(self, feats: torch.Tensor, segment: torch.Tensor, batch_size: int) -> torch.Tensor:
        powered = feats.clamp(min=self.eps).pow(self.p)
        counts = torch.bincount(segment, minlength=batch_size).clamp_(min=1).to(feats.dtype)
        mean = segment_sum(powered, segment, batch_size) / counts[:, None]
        return mean.pow(1.0 / self.p)


class ContextGating(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.randn(dim, dim) / math.sqrt(dim))
        self.bn = nn.BatchNorm1d(dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * torch.sigmoid(self.bn(x @ self.weight))


class NetVLAD(nn.Module):
    """NetVLADLoupe as in PointNetVLAD's PyTorch port: soft assignment with batch norm, residuals
    to learned centres, intra- and global L2 normalisation, FC to ``output_dim``, BN, gating."""

    def __init__(
        self, feature_size: int, cluster_size: int = 64, output_dim: int = 256, gating: bool = True
    ) -> None:
        super().__init__()
        scale = 1.0 / math.sqrt(feature_size)
        self.cluster_weights = nn.Parameter(torch.randn(feature_size, cluster_size) * scale)
        self.cluster_weights2 = nn.Parameter(torch.randn(1, feature_size, cluster_size) * scale)
        self.hidden1_weights = nn.Parameter(
            torch.randn(cluster_size * feature_size, output_dim) / math.sqrt(cluster_size)
        )
        self.assignment_bn = nn.BatchNorm1d(cluster_size)
        self.output_bn = nn.BatchNorm1d(output_dim)
        self.gating = ContextGating(output_dim) if gating else nn.Identity()
        self.feature_size, self.cluster_size = feature_size, cluster_size

    def _assign(self, flat_feats: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.assignment_bn(flat_feats @ self.cluster_weights), dim=1)

    def _descriptor(self, feats: torch.Tensor, assign: torch.Tensor) -> torch.Tensor:
        # The residual sum_i a_ik (x_i - c_k) is the difference of two large, nearly equal sums
        # once features sit near their centres (a trained model's): in fp32 even under bf16
        # autocast, where it was mostly rounding (tests/test_precision.py). It costs 6-14 % of a
        # bf16 training step (docs/benchmarks.md, "NetVLAD's residual in fp32").
        with torch.autocast(feats.device.type, enabled=False):
            return self._descriptor_fp32(feats.float(), assign.float())

    def _descriptor_fp32(self, feats: torch.Tensor, assign: torch.Tensor) -> torch.Tensor:
        # feats (B, N, F), assign (B, N, K); padded rows are zero in both.
        a = assign.sum(dim=1, keepdim=True) * self.cluster_weights2  # (B, F, K)
        # (assign^T feats)^T rather than feats^T assign: same values, but the gradient w.r.t. the
        # (B, N, F) features comes out contiguous (measured: -0.6 s of copies per PNV step).
        vlad = (assign.transpose(1, 2) @ feats).transpose(1, 2) - a
        vlad = F.normalize(vlad, dim=1).reshape(len(feats), -1)
        vlad = F.normalize(vlad, dim=1) @ self.hidden1_weights
        return self.gating(self.output_bn(vlad))

    def forward_dense(self, feats: torch.Tensor) -> torch.Tensor:
        """(B, N, F) clouds of equal size (PointNetVLAD)."""
        b, n, f = feats.shape
        assign = self._assign(feats.reshape(b * n, f)).reshape(b, n, self.cluster_size)
        return self._descriptor(feats, assign)

    def forward(self, feats: torch.Tensor, segment: torch.Tensor, batch_size: int) -> torch.Tensor:
        """(M, F) features of all points with their cloud index (clouds of any size): padded to
        (B, N_max, F) so the aggregation is one batched matmul, not an (M, F, K) tensor."""
        assign = self._assign(feats)
        counts = torch.bincount(segment, minlength=batch_size)
        order = torch.argsort(segment, stable=True)
        starts = torch.cumsum(counts, 0) - counts
        slot = torch.empty_like(segment)
        slot[order] = torch.arange(len(segment), device=segment.device) - starts[segment[order]]
        n_max = int(counts.max())
        padded_f = feats.new_zeros(batch_size, n_max, feats.shape[1])
        padded_a = assign.new_zeros(batch_size, n_max, self.cluster_size)
        padded_f[segment, slot] = feats
        padded_a[segment, slot] = assign
        return self._descriptor(padded_f, padded_a)
