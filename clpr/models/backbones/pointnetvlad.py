"""PointNetVLAD (Uy & Lee, CVPR 2018) as in the PyTorch port InCloud uses: PointNet with input
(3x3, no BN) and feature (64x64) transforms, conv stack 64-64-64-128-1024, NetVLAD with 64 clusters
and context gating -> 256-d. Written channels-last with ``nn.Linear`` on (B*N, C): the same maths
as the port's 1x1 ``Conv2d`` but without transposes (measured 4.9 s vs 6.5 s per batch of 16)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from clpr.models.heads import NetVLAD
from clpr.models.output import ModelOutput
from clpr.models.precision import autocast_forward
from clpr.registry import register


def _mlp(sizes: list[int], bn: bool, last_relu: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b, bias=not bn))  # BN's shift makes a bias redundant
        if bn:
            layers.append(nn.BatchNorm1d(b))
        if last_relu or i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class _MaxOverPoints(torch.autograd.Function):
    """``x.amax(dim=1)`` with a leaner backward: autograd's amax backward makes four full-size
    (B, N, 1024) passes plus copies (0.8 s of a 4.3 s PointNetVLAD step, measured); this one makes
    two. Same gradient: split evenly among tied maxima."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        peak = x.amax(dim=1)
        ctx.save_for_backward(x, peak)
        return peak

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        x, peak = ctx.saved_tensors
        winner = x == peak[:, None, :]
        share = grad / winner.view(torch.uint8).sum(dim=1, dtype=torch.int32)  # fastest count
        return torch.where(winner, share[:, None, :], grad.new_zeros(()))


def max_over_points(x: torch.Tensor) -> torch.Tensor:
    """(B, N, C) -> (B, C)."""
    return _MaxOverPoints.apply(x)


class TransformNet(nn.Module):
    """STN: per-point MLP, max over points, FC to a k x k matrix initialised to the identity."""

    def __init__(self, k: int, bn: bool) -> None:
        super().__init__()
        self.k = k
        self.point_mlp = _mlp([k, 64, 128, 1024], bn)
        self.fc = nn.Sequential(_mlp([1024, 512, 256], bn), nn.Linear(256, k * k))
        nn.init.zeros_(self.fc[-1].weight)
        nn.init.zeros_(self.fc[-1].bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # x (B, N, k) -> (B, k, k)
        b, n, k = x.shape
        pooled = max_over_points(self.point_mlp(x.reshape(b * n, k)).reshape(b, n, -1))
        return self.fc(pooled).reshape(b, k, k) + torch.eye(k, device=x.device, dtype=x.dtype)


class PointNetVLAD(nn.Module):
    def __init__(self, num_points: int, output_dim: int, clusters: int, gating: bool) -> None:
        super().__init__()
        self.num_points = num_points
        self.input_transform = TransformNet(3, bn=False)
        self.mlp1 = _mlp([3, 64, 64], bn=True)
        self.feature_transform = TransformNet(64, bn=True)
        self.mlp2 = _mlp([64, 64, 128, 1024], bn=True, last_relu=False)
        self.netvlad = NetVLAD(1024, clusters, output_dim, gating)

    @autocast_forward
    def forward(self, clouds: torch.Tensor) -> ModelOutput:
        b, n, _ = clouds.shape
        if n != self.num_points:
            raise ValueError(f"PointNetVLAD expects {self.num_points} points per cloud, got {n}")
        x = clouds @ self.input_transform(clouds)  # (B, N, 3)
        x = self.mlp1(x.reshape(b * n, 3)).reshape(b, n, 64)
        x = x @ self.feature_transform(x)
        x = self.mlp2(x.reshape(b * n, 64)).reshape(b, n, 1024)
        return ModelOutput(self.netvlad.forward_dense(x))


@register("backbones", "pointnetvlad")
@dataclass
class PointNetVLADParams:
    num_points: int = 4096
    output_dim: int = 256
    clusters: int = 64
    gating: bool = True

    def build(self) -> nn.Module:
        return PointNetVLAD(self.num_points, self.output_dim, self.clusters, self.gating)
