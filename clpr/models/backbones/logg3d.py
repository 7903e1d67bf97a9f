"""LoGG3D-Net as CCL/MICL (and the KDF paper) use it on 4096-point submaps: the SPVCNN
point-voxel U-Net (cr = 0.64) gives per-point 256-d features, and max pooling replaces the
second-order pooling ("it doesn't work on Oxford and In-house"); no local-consistency loss.

Voxels at 0.01 (the quantisation the CL repos pass as ``mink_quantization_size``); point features
are xyz plus a zero intensity channel, as CCL's 4-channel input. torchsparse (CUDA-only, not on
PyPI) is replaced by clpr's sparse convolution and point-voxel transfers.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from clpr.models.output import ModelOutput
from clpr.models.precision import autocast_forward
from clpr.models.sparse import (
    SparseBatchNorm,
    SparseConv3d,
    SparseConvTranspose3d,
    SparseReLU,
    SparseTensor,
    cat_features,
    conv_bn_relu,
    global_max_pool,
    quantize,
)
from clpr.models.sparse.pointvoxel import point_to_voxel, voxel_to_point
from clpr.registry import register


class ResidualBlock(nn.Module):
    def __init__(self, inc: int, outc: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            SparseConv3d(inc, outc, 3),
            SparseBatchNorm(outc),
            SparseReLU(),
            SparseConv3d(outc, outc, 3),
            SparseBatchNorm(outc),
        )
        self.downsample = (
            nn.Identity()
            if inc == outc
            else nn.Sequential(SparseConv3d(inc, outc, 1), SparseBatchNorm(outc))
        )
        self.relu = SparseReLU()

    def forward(self, x: SparseTensor) -> SparseTensor:
        out, skip = self.net(x), self.downsample(x)
        return self.relu(out.with_feats(out.feats + skip.feats))


def _down_stage(inc: int, outc: int) -> nn.Sequential:
    return nn.Sequential(
        conv_bn_relu(SparseConv3d(inc, inc, 2, stride=2), inc),
        ResidualBlock(inc, outc),
        ResidualBlock(outc, outc),
    )


class _UpStage(nn.Module):
    def __init__(self, inc: int, skipc: int, outc: int) -> None:
        super().__init__()
        self.up = conv_bn_relu(SparseConvTranspose3d(inc, outc), outc)
        self.fuse = nn.Sequential(ResidualBlock(outc + skipc, outc), ResidualBlock(outc, outc))

    def forward(self, x: SparseTensor, skip: SparseTensor) -> SparseTensor:
        return self.fuse(cat_features(self.up(x), skip))


def _point_mlp(inc: int, outc: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inc, outc), nn.BatchNorm1d(outc), nn.ReLU(True))


class SPVCNN(nn.Module):
    def __init__(self, in_channels: int, output_dim: int, cr: float, dropout: float) -> None:
        super().__init__()
        cs = [int(cr * c) for c in (32, 32, 64, 128, 256, 256, 128, 96, 96)]
        self.stem = nn.Sequential(
            conv_bn_relu(SparseConv3d(in_channels, cs[0], 3), cs[0]),
            conv_bn_relu(SparseConv3d(cs[0], cs[0], 3), cs[0]),
        )
        self.down = nn.ModuleList([_down_stage(cs[i], cs[i + 1]) for i in range(4)])
        self.up = nn.ModuleList(
            [
                _UpStage(cs[4], cs[3], cs[5]),
                _UpStage(cs[5], cs[2], cs[6]),
                _UpStage(cs[6], cs[1], cs[7]),
                _UpStage(cs[7], cs[0], cs[8]),
            ]
        )
        self.point_mlps = nn.ModuleList(
            [_point_mlp(cs[0], cs[4]), _point_mlp(cs[4], cs[6]), _point_mlp(cs[6], cs[8])]
        )
        self.classifier = nn.Linear(cs[8], output_dim)
        self.dropout = nn.Dropout(dropout)

    def forward(self, voxels: SparseTensor, points: torch.Tensor, point_feats: torch.Tensor):
        x0 = self.stem(point_to_voxel(voxels, points, point_feats))
        z0 = voxel_to_point(x0, points)
        x1 = self.down[0](point_to_voxel(x0, points, z0))
        x2 = self.down[1](x1)
        x3 = self.down[2](x2)
        x4 = self.down[3](x3)
        z1 = voxel_to_point(x4, points) + self.point_mlps[0](z0)
        y = point_to_voxel(x4, points, z1)
        y = self.up[1](self.up[0](y.with_feats(self.dropout(y.feats)), x3), x2)
        z2 = voxel_to_point(y, points) + self.point_mlps[1](z1)
        y = point_to_voxel(y, points, z2)
        y = self.up[3](self.up[2](y.with_feats(self.dropout(y.feats)), x1), x0)
        z3 = voxel_to_point(y, points) + self.point_mlps[2](z2)
        return self.classifier(z3)  # (P, output_dim) per point


class LoGG3D(nn.Module):
    def __init__(self, net: SPVCNN, voxel_size: float, normalize: bool) -> None:
        super().__init__()
        self.net, self.voxel_size, self.normalize = net, voxel_size, normalize

    @autocast_forward
    def forward(self, clouds: torch.Tensor) -> ModelOutput:
        b, n, _ = clouds.shape
        q = quantize(clouds, self.voxel_size)
        flat = clouds.reshape(b * n, 3)
        point_feats = torch.cat([flat, flat.new_zeros(b * n, 1)], dim=1)  # xyz + intensity 0
        per_point = self.net(q.tensor, q.points, point_feats)
        pooled = global_max_pool(per_point, q.points[:, 0].long(), b)
        return ModelOutput(F.normalize(pooled, dim=1) if self.normalize else pooled)


@register("backbones", "logg3d")
@dataclass
class LoGG3DParams:
    output_dim: int = 256
    cr: float = 0.64
    dropout: float = 0.3
    voxel_size: float = 0.01
    # LoGG3D-Net L2-normalises its global descriptor. Without it the max-pooled point features
    # reach norms ~70 at initialisation and margin-0.2 triplet training on them was erratic
    # (measured on the tiny benchmark: loss 24 -> 33 -> 19 -> 26 over four epochs).
    normalize: bool = True

    def build(self) -> nn.Module:
        net = SPVCNN(4, self.output_dim, self.cr, self.dropout)
        return LoGG3D(net, self.voxel_size, self.normalize)
