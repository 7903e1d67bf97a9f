"""MinkLoc3D (Komorowski, WACV 2021) and its v2 settings, on clpr's sparse convolution.

MinkFPN: conv0 (k=5), bottom-up stages [k2s2 conv + BN + ReLU + residual blocks], top-down steps
(1x1 lateral to the feature size, k2s2 transposed conv, plus a lateral from the finer stage), then
GeM pooling (learnable p) -> not-normalised descriptor. Input: coordinates quantised at 0.01 with a
constant feature 1, as ``ME.utils.sparse_quantize`` in the original.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from clpr.models.heads import GeM
from clpr.models.output import ModelOutput
from clpr.models.precision import autocast_forward
from clpr.models.sparse import (
    SparseBatchNorm,
    SparseConv3d,
    SparseConvTranspose3d,
    SparseReLU,
    SparseTensor,
    conv_bn_relu,
    global_avg_pool,
    quantize,
)
from clpr.registry import register


class BasicBlock(nn.Module):
    def __init__(self, in_planes: int, planes: int, eca: bool = False) -> None:
        super().__init__()
        self.conv1, self.bn1 = SparseConv3d(in_planes, planes, 3), SparseBatchNorm(planes)
        self.conv2, self.bn2 = SparseConv3d(planes, planes, 3), SparseBatchNorm(planes)
        self.eca = ECA(planes) if eca else None
        self.relu = SparseReLU()
        self.downsample = None
        if in_planes != planes:
            self.downsample = nn.Sequential(
                SparseConv3d(in_planes, planes, 1), SparseBatchNorm(planes)
            )

    def forward(self, x: SparseTensor) -> SparseTensor:
        out = self.bn2(self.conv2(self.relu(self.bn1(self.conv1(x)))))
        if self.eca is not None:
            out = self.eca(out)
        identity = x if self.downsample is None else self.downsample(x)
        return self.relu(out.with_feats(out.feats + identity.feats))


class ECA(nn.Module):
    """Efficient channel attention (MinkLoc3Dv2's ECABasicBlock): per-cloud channel gates."""

    def __init__(self, channels: int, kernel: int = 3) -> None:
        super().__init__()
        self.conv = nn.Conv1d(1, 1, kernel, padding=kernel // 2, bias=False)

    def forward(self, x: SparseTensor) -> SparseTensor:
        batch_size = int(x.batch.max()) + 1
        pooled = global_avg_pool(x, batch_size)  # (B, C)
        gates = torch.sigmoid(self.conv(pooled[:, None, :]))[:, 0, :]
        return x.with_feats(x.feats * gates.index_select(0, x.batch))


class MinkFPN(nn.Module):
    def __init__(
        self,
        planes: tuple[int, ...],
        layers: tuple[int, ...],
        num_top_down: int,
        conv0_kernel: int,
        feature_size: int,
        eca: bool,
    ) -> None:
        super().__init__()
        if not 0 < num_top_down <= len(planes) - 1:
            raise ValueError("num_top_down must be in 1..len(planes)-1")
        self.num_top_down = num_top_down
        self.conv0 = conv_bn_relu(SparseConv3d(1, planes[0], conv0_kernel), planes[0])
        self.down = nn.ModuleList()
        self.blocks = nn.ModuleList()
        in_planes = planes[0]
        for p, n in zip(planes, layers):
            self.down.append(
                conv_bn_relu(SparseConv3d(in_planes, in_planes, 2, stride=2), in_planes)
            )
            self.blocks.append(
                nn.Sequential(*[BasicBlock(in_planes if i == 0 else p, p, eca) for i in range(n)])
            )
            in_planes = p
        self.lateral = nn.ModuleList(
            [SparseConv3d(planes[-1 - i], feature_size, 1) for i in range(num_top_down + 1)]
        )
        self.up = nn.ModuleList(
            [SparseConvTranspose3d(feature_size, feature_size) for _ in range(num_top_down)]
        )

    def forward(self, x: SparseTensor) -> SparseTensor:
        x = self.conv0(x)
        skips = []
        for down, block in zip(self.down, self.blocks):
            x = block(down(x))
            skips.append(x)
        x = self.lateral[0](skips[-1])
        for i, up in enumerate(self.up):
            lateral = self.lateral[i + 1](skips[-2 - i])
            x = up(x)
            x = x.with_feats(x.feats + lateral.feats)
        return x


class MinkLoc3D(nn.Module):
    def __init__(self, fpn: MinkFPN, voxel_size: float) -> None:
        super().__init__()
        self.fpn, self.pool, self.voxel_size = fpn, GeM(), voxel_size

    @autocast_forward
    def forward(self, clouds: torch.Tensor) -> ModelOutput:
        q = quantize(clouds, self.voxel_size)
        y = self.fpn(q.tensor)
        return ModelOutput(self.pool(y.feats, y.batch, len(clouds)))


@register("backbones", "minkloc3d")
@dataclass
class MinkLoc3DParams:
    planes: tuple[int, ...] = (32, 64, 64)
    layers: tuple[int, ...] = (1, 1, 1)
    num_top_down: int = 1
    conv0_kernel: int = 5
    feature_size: int = 256
    eca: bool = False
    voxel_size: float = 0.01

    def build(self) -> nn.Module:
        fpn = MinkFPN(
            tuple(self.planes),
            tuple(self.layers),
            self.num_top_down,
            self.conv0_kernel,
            self.feature_size,
            self.eca,
        )
        return MinkLoc3D(fpn, self.voxel_size)


@register("backbones", "minkloc3dv2")
@dataclass
class MinkLoc3Dv2Params(MinkLoc3DParams):
    """MinkLoc3Dv2's ``minkloc3dv2.txt``: planes 64,128,64,32, two top-down steps, ECA blocks."""

    planes: tuple[int, ...] = (64, 128, 64, 32)
    layers: tuple[int, ...] = (1, 1, 1, 1)
    num_top_down: int = 2
    eca: bool = True
