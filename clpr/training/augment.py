"""Training augmentation as MinkLoc3D intends it (and InCloud/CCL/MICL silently never apply:
their per-cloud transform is passed as ``image_path``, anchors.md section 4).

Per cloud: jitter (sigma 0.001, clipped at 0.002), removal of up to 10 % of points, translation
(sigma 0.01), and with probability 0.4 erasing of a random box. Per batch: yaw rotation (+-5 deg),
x and y flips (25 % each). Removed or erased points are replaced by duplicates of kept points
rather than zeroed (MinkLoc3D zeroes them): the cloud keeps exactly N points for PointNetVLAD, and
a sparse backbone does not see a spurious occupied voxel at the origin.
"""

from __future__ import annotations

import math

import torch

from clpr.training.augment_params import AugmentConfig


def _replace(cloud: torch.Tensor, drop: torch.Tensor, g: torch.Generator) -> torch.Tensor:
    keep = torch.nonzero(~drop).squeeze(1)
    if len(keep) == 0 or not drop.any():
        return cloud
    fill = keep[torch.randint(len(keep), (int(drop.sum()),), generator=g)]
    out = cloud.clone()
    out[drop] = cloud[fill]
    return out


def augment_cloud(cloud: torch.Tensor, cfg: AugmentConfig, g: torch.Generator) -> torch.Tensor:
    """(N, 3) -> (N, 3)."""
    n = len(cloud)
    noise = (torch.randn(cloud.shape, generator=g) * cfg.jitter_sigma).clamp(
        -cfg.jitter_clip, cfg.jitter_clip
    )
    cloud = cloud + noise
    share = float(torch.rand((), generator=g)) * cfg.remove_max_share
    drop = torch.rand(n, generator=g) < share
    cloud = _replace(cloud, drop, g)
    cloud = cloud + torch.randn(3, generator=g) * cfg.translate_sigma
    if float(torch.rand((), generator=g)) < cfg.erase_prob:
        lo, hi = cloud.min(0).values, cloud.max(0).values
        size = (hi - lo) * (
            cfg.erase_scale[0]
            + torch.rand(3, generator=g) * (cfg.erase_scale[1] - cfg.erase_scale[0])
        )
        corner = lo + torch.rand(3, generator=g) * (hi - lo - size)
        inside = ((cloud >= corner) & (cloud <= corner + size)).all(dim=1)
        cloud = _replace(cloud, inside, g)
    return cloud.clamp(-1.0, 1.0)


def augment_batch(clouds: torch.Tensor, cfg: AugmentConfig, g: torch.Generator) -> torch.Tensor:
    """(B, N, 3): per-cloud augmentation, then one yaw rotation and flips for the whole batch."""
    if not cfg.enabled:
        return clouds
    clouds = torch.stack([augment_cloud(c, cfg, g) for c in clouds])
    yaw = math.radians(cfg.yaw_max_deg) * (2 * float(torch.rand((), generator=g)) - 1)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=clouds.dtype)
    clouds = clouds @ rot.T
    flips = torch.ones(3, dtype=clouds.dtype)
    for axis in (0, 1):
        if float(torch.rand((), generator=g)) < cfg.flip_prob:
            flips[axis] = -1.0
    # the rotated cloud may leave [-1, 1] by up to sin(5 deg); keep the model's input contract
    return (clouds * flips).clamp(-1.0, 1.0)
