"""Scan preprocessing shared by every dataset and by the synthetic generator (one copy).

The paper (Sec. V-A) and its lineage: remove the ground, crop, downsample to exactly 4096 points,
normalise to [-1, 1]. Steps follow InCloud's MulRan script (range filter, RANSAC ground plane,
crop, voxel downsampling with a growing voxel until <= N points, padding with random duplicates)
and the two normalisations in use: PointNetVLAD's (centroid, mean distance 0.5, clip) and
LoGG3D-Net's ``pnv_preprocessing`` (centroid, divide by max |coordinate|).

Ground removal is a small vectorised RANSAC written here rather than open3d's ``segment_plane``:
open3d is a ~400 MB wheel for one function, and our version adds a prior open3d lacks (the plane
must be near-horizontal, so a large building facade can never be taken for the ground).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from clpr.errors import ClprError


@dataclass(frozen=True)
class PreprocessConfig:
    min_range_m: float = 0.1
    max_range_m: float = 80.0
    ground: Literal["ransac", "none"] = "ransac"
    ground_distance_m: float = 0.25  # points closer than this to the plane are ground
    ground_max_tilt_deg: float = 15.0
    crop_radius_m: float = 25.0  # horizontal radius kept around the sensor
    num_points: int = 4096
    voxel_start_m: float = 0.3
    voxel_growth: float = 1.03  # multiplicative, instead of InCloud's +0.01 m steps (fewer passes)
    normalise: Literal["mean_distance", "max_abs"] = "max_abs"
    ransac_iterations: int = 64
    # "incloud": InCloud's MulRan script step by step instead (clpr.data.preprocess_incloud;
    # the fields above are then unused)
    recipe: Literal["clpr", "incloud"] = "clpr"


# Raw spinning-LiDAR scans (MulRan Ouster, KITTI Velodyne, the synthetic campus/riverside/unseen
# sensors, user scans given to `clpr index`): InCloud's MulRan recipe.
RAW_SCAN_PREPROCESS = PreprocessConfig(min_range_m=0.1, max_range_m=80.0, crop_radius_m=25.0)
INCLOUD_PREPROCESS = PreprocessConfig(recipe="incloud")  # clpr prepare mulran --preprocess incloud


def range_filter(points: np.ndarray, lo: float, hi: float) -> np.ndarray:
    r = np.linalg.norm(points[:, :3], axis=1)
    return points[(r > lo) & (r < hi)]


def fit_ground_plane(
    points: np.ndarray,
    rng: np.random.Generator,
    iterations: int = 64,
    distance: float = 0.25,
    max_tilt_deg: float = 15.0,
) -> np.ndarray | None:
    """RANSAC plane ``(a, b, c, d)`` with unit upward normal (c > 0), refined by least squares.

    Hypotheses come from the lowest 30 % of points (the ground is below the sensor) and must be
    tilted less than ``max_tilt_deg``; returns None when no hypothesis qualifies.
    """
    if len(points) < 3:
        return None
    low = points[points[:, 2] <= np.quantile(points[:, 2], 0.3)]
    if len(low) < 3:
        return None
    sample = low[rng.integers(0, len(low), size=(iterations, 3))]  # (K, 3, 3)
    normals = np.cross(sample[:, 1] - sample[:, 0], sample[:, 2] - sample[:, 0])
    norms = np.linalg.norm(normals, axis=1)
    valid = norms > 1e-9
    normals = normals[valid] / norms[valid, None]
    normals *= np.sign(normals[:, 2:3] + 1e-12)
    upright = normals[:, 2] >= np.cos(np.radians(max_tilt_deg))
    normals, anchors = normals[upright], sample[valid][upright][:, 0]
    if len(normals) == 0:
        return None
    offsets = -np.einsum("kd,kd->k", normals, anchors)
    probe = points[rng.integers(0, len(points), size=min(len(points), 4000))]
    inliers = np.abs(probe @ normals.T + offsets) < distance  # (M, K)
    best = int(np.argmax(inliers.sum(axis=0)))
    plane = np.append(normals[best], offsets[best])
    return _refine_plane(points, plane, distance)


def _refine_plane(points: np.ndarray, plane: np.ndarray, distance: float) -> np.ndarray:
    near = points[np.abs(points @ plane[:3] + plane[3]) < distance]
    if len(near) < 3:
        return plane
    centre = near.mean(axis=0)
    normal = np.linalg.svd(near - centre, full_matrices=False)[2][-1]
    normal *= np.sign(normal[2] + 1e-12)
    if normal[2] < np.cos(np.radians(30.0)):  # refinement drifted toward a wall: keep RANSAC's
        return plane
    return np.append(normal, -normal @ centre)


def remove_ground(
    points: np.ndarray, rng: np.random.Generator, cfg: PreprocessConfig
) -> np.ndarray:
    plane = fit_ground_plane(
        points, rng, cfg.ransac_iterations, cfg.ground_distance_m, cfg.ground_max_tilt_deg
    )
    if plane is None:
        return points
    return points[points @ plane[:3] + plane[3] >= cfg.ground_distance_m]


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point (the mean) per occupied voxel."""
    keys = np.floor(points / voxel).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    linear = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, inverse, counts = np.unique(linear, return_inverse=True, return_counts=True)
    sums = np.stack(
        [np.bincount(inverse, weights=points[:, k], minlength=len(counts)) for k in range(3)],
        axis=1,
    )
    return sums / counts[:, None]


def downsample_to(
    points: np.ndarray, n: int, rng: np.random.Generator, voxel_start: float, growth: float
) -> np.ndarray:
    """Voxel-downsample with the smallest voxel (>= ``voxel_start``) giving <= n points, then pad
    with random duplicates to exactly n (InCloud's MulRan recipe)."""
    reduced = voxel_downsample(points, voxel_start)
    if len(reduced) > n:
        reduced = _search_voxel(points, n, voxel_start, len(reduced), growth)
    if len(reduced) < n:
        extra = reduced[rng.integers(0, len(reduced), size=n - len(reduced))]
        reduced = np.concatenate([reduced, extra])
    return reduced


def _search_voxel(
    points: np.ndarray, n: int, too_small: float, count: int, growth: float
) -> np.ndarray:
    # InCloud steps the voxel by +0.01 m until <= n points (dozens of passes). We bracket it
    # with geometric jumps (a surface's count falls ~ voxel^-2), then bisect until the result is
    # within 3 % of n or the bracket is within ``growth``: the same answer in ~6 passes.
    big = too_small * max(growth, (count / n) ** 0.5)
    best = voxel_downsample(points, big)
    while len(best) > n:
        too_small, big = big, big * max(growth, (len(best) / n) ** 0.5)
        best = voxel_downsample(points, big)
    while len(best) < 0.97 * n and big / too_small > growth:
        mid = (too_small * big) ** 0.5
        candidate = voxel_downsample(points, mid)
        if len(candidate) > n:
            too_small = mid
        else:
            big, best = mid, candidate
    return best


def normalise(points: np.ndarray, mode: str) -> np.ndarray:
    centred = points - points.mean(axis=0)
    if mode == "mean_distance":  # PointNetVLAD: mean distance to centroid 0.5, then clip
        scale = 2.0 * np.linalg.norm(centred, axis=1).mean()
        return np.clip(centred / max(scale, 1e-9), -1.0, 1.0)
    if mode == "max_abs":  # LoGG3D-Net pnv_preprocessing
        return centred / max(np.abs(centred).max(), 1e-9)
    raise ValueError(f"unknown normalisation '{mode}'")


def preprocess(
    points: np.ndarray, cfg: PreprocessConfig, rng: np.random.Generator, source: str = "scan"
) -> np.ndarray:
    """Raw sensor-frame points (M, >=3) -> (num_points, 3) float64 cloud in [-1, 1]."""
    if cfg.recipe == "incloud":
        from clpr.data.preprocess_incloud import preprocess_incloud

        return preprocess_incloud(points, rng, source)
    pts = np.asarray(points, dtype=np.float64)[:, :3]
    pts = pts[np.isfinite(pts).all(axis=1)]
    pts = range_filter(pts, cfg.min_range_m, cfg.max_range_m)
    if cfg.ground == "ransac":
        pts = remove_ground(pts, rng, cfg)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= cfg.crop_radius_m]
    if len(pts) < 16:
        raise ClprError(f"{source}: only {len(pts)} points left after ground removal and crop")
    cloud = downsample_to(pts, cfg.num_points, rng, cfg.voxel_start_m, cfg.voxel_growth)
    return normalise(cloud, cfg.normalise)
