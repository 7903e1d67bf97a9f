"""Batch norm over the whole global batch of a data-parallel run (CPU and GPU).

torch's ``SyncBatchNorm`` accepts only GPU tensors; this one all-reduces per-channel sums with
autograd (``torch.distributed.nn``), so it works with gloo on CPU too. Outside a multi-process
group, or in eval mode, it is exactly ``nn.BatchNorm1d``.
"""

from __future__ import annotations

import torch
import torch.distributed as dist
import torch.distributed.nn.functional as dist_nn
from torch import nn


def active() -> bool:
    return dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1


class DistBatchNorm1d(nn.BatchNorm1d):
    """BatchNorm1d whose training statistics cover the whole global batch when distributed."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not (self.training and active()) or x.dim() != 2:
            return super().forward(x)
        # Two passes (mean, then centred squares) as torch's kernels do: E[x^2] - E[x]^2 loses
        # precision in float32 when |mean| >> std, which the occupancy-fed first layers have.
        count = x.new_tensor([float(x.shape[0])])
        sums = dist_nn.all_reduce(torch.cat([x.sum(0), count]))
        n = sums[-1]
        mean = sums[:-1] / n
        var = dist_nn.all_reduce(((x - mean) ** 2).sum(0)) / n
        if self.track_running_stats and self.running_mean is not None:
            with torch.no_grad():
                self.num_batches_tracked += 1
                m = (
                    self.momentum
                    if self.momentum is not None
                    else 1.0 / float(self.num_batches_tracked)
                )
                self.running_mean.mul_(1 - m).add_(mean.detach(), alpha=m)
                unbiased = var.detach() * (n / (n - 1).clamp_min(1.0))
                self.running_var.mul_(1 - m).add_(unbiased, alpha=m)
        y = (x - mean) / torch.sqrt(var + self.eps)
        return y * self.weight + self.bias if self.affine else y
