"""InCloud's MulRan preprocessing, step by step (``clpr prepare mulran --preprocess incloud``).

For comparing with published MulRan numbers on equal data. A reading of InCloud's
``generating_queries/MulRan/pre-process.py`` (``get_pointcloud_tensor`` + ``pnv_preprocessing``);
where clpr's own recipe (``clpr.data.preprocess``) differs, and why, is in docs/datasets.md:

1. keep 0.1 < r < 80 m (3-D range);
2. RANSAC plane (open3d ``segment_plane(0.2, 3, 250)``: 250 hypotheses from 3 random points,
   the one with most points closer than 0.2 m wins) and drop its inliers, above and below it;
3. keep r <= 25 m (a 3-D sphere);
4. while more than 4096 points: voxel-downsample the current cloud (open3d's grid anchored at
   its min bound, one averaged point per voxel) at 0.3 m, then 0.31 m, ... (+0.01 m each pass);
5. pad to 4096 with distinct random points (``np.random.choice(..., replace=False)``: a cloud
   with fewer than 2048 points cannot be padded, InCloud's script fails there);
6. centre x and y on their mean (z is not centred);
7. divide the coordinates by 1000.

The RANSAC hypotheses are drawn from clpr's generator, not open3d's, so the plane found on a
real scan can differ in its last decimals; every other step is deterministic and exact.
"""

from __future__ import annotations

import numpy as np

from clpr.errors import ClprError

NUM_POINTS = 4096
PLANE_DISTANCE_M, PLANE_ITERATIONS = 0.2, 250
CROP_RADIUS_M, VOXEL_START_M, VOXEL_STEP_M = 25.0, 0.3, 0.01
SCALE = 1000.0


def segment_plane(points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Boolean inlier mask of the RANSAC plane with most points within 0.2 m."""
    best, best_count = np.zeros(len(points), bool), -1
    if len(points) < 3:
        return best
    for _ in range(PLANE_ITERATIONS):
        a, b, c = points[rng.choice(len(points), 3, replace=False)]
        normal = np.cross(b - a, c - a)
        norm = np.linalg.norm(normal)
        if norm < 1e-12:
            continue
        normal /= norm
        inliers = np.abs((points - a) @ normal) < PLANE_DISTANCE_M
        count = int(inliers.sum())
        if count > best_count:
            best, best_count = inliers, count
    return best


def voxel_down_sample(points: np.ndarray, voxel: float) -> np.ndarray:
    """open3d ``voxel_down_sample_and_trace(voxel, min_bound, max_bound)``: the grid starts at the
    cloud's min bound; each occupied voxel gives the mean of its points."""
    keys = np.floor((points - points.min(axis=0)) / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None]


def preprocess_incloud(
    points: np.ndarray, rng: np.random.Generator, source: str = "scan"
) -> np.ndarray:
    """Raw sensor-frame points (M, >=3) -> (4096, 3) float64, as InCloud's script makes them."""
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    r = np.linalg.norm(xyz, axis=1)
    xyz = xyz[(r > 0.1) & (r < 80.0)]
    xyz = xyz[~segment_plane(xyz, rng)]
    xyz = xyz[np.linalg.norm(xyz, axis=1) <= CROP_RADIUS_M]
    voxel = VOXEL_START_M
    while len(xyz) > NUM_POINTS:
        xyz = voxel_down_sample(xyz, voxel)
        voxel += VOXEL_STEP_M
    missing = NUM_POINTS - len(xyz)
    if missing > len(xyz):
        raise ClprError(
            f"{source}: {len(xyz)} points after ground removal and crop; InCloud's padding "
            f"(distinct random points) needs at least {NUM_POINTS // 2}"
        )
    if missing > 0:
        extra = rng.choice(len(xyz), missing, replace=False)
        xyz = np.concatenate([xyz, xyz[extra]])
    xyz[:, :2] -= xyz[:, :2].mean(axis=0)
    return xyz / SCALE
