import numpy as np
import pytest

from clpr.data.preprocess import (
    PreprocessConfig,
    downsample_to,
    fit_ground_plane,
    normalise,
    preprocess,
    voxel_downsample,
)
from clpr.errors import ClprError


def _scene(rng, tilt_deg=2.0):
    """A tilted ground plane (12k points), a tall facade (6k) and a few objects (2k)."""
    ground = np.column_stack([rng.uniform(-30, 30, (12000, 2)), rng.normal(0, 0.02, 12000)])
    facade = np.column_stack(
        [
            np.full(6000, 12.0) + rng.normal(0, 0.02, 6000),
            rng.uniform(-30, 30, 6000),
            rng.uniform(0, 20, 6000),
        ]
    )
    objects = np.column_stack([rng.uniform(-20, 20, (2000, 2)), rng.uniform(0.5, 3, 2000)])
    pts = np.vstack([ground, facade, objects])
    t = np.radians(tilt_deg)
    rot = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    labels = np.r_[np.zeros(12000), np.ones(8000)].astype(bool)
    return (pts - [0, 0, 1.8]) @ rot.T, labels


def test_ransac_finds_tilted_ground_and_never_the_facade():
    rng = np.random.default_rng(0)
    pts, non_ground = _scene(rng)
    plane = fit_ground_plane(pts, rng)
    assert plane[2] > np.cos(np.radians(5))  # near-vertical normal: not the facade
    height = pts @ plane[:3] + plane[3]
    assert np.mean(np.abs(height[~non_ground]) < 0.25) > 0.98
    kept = height >= 0.25
    assert kept[non_ground].mean() > 0.95 and kept[~non_ground].mean() < 0.02


def test_voxel_downsample_one_point_per_voxel():
    pts = np.array([[0.01, 0.01, 0.01], [0.02, 0.02, 0.02], [0.5, 0.5, 0.5]])
    out = voxel_downsample(pts, 0.1)
    assert len(out) == 2
    np.testing.assert_allclose(sorted(out[:, 0]), [0.015, 0.5])


@pytest.mark.parametrize("n_in", [1000, 30000])
def test_downsample_to_exactly_n(n_in):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-20, 20, (n_in, 3))
    out = downsample_to(pts, 4096, rng, 0.3, 1.03)
    assert out.shape == (4096, 3)
    if n_in > 4096:
        assert len(np.unique(out, axis=0)) > 3500  # voxelised to just under n, little padding


def test_normalisations_stay_in_unit_cube():
    rng = np.random.default_rng(2)
    pts = rng.normal(0, 10, (5000, 3)) + 100
    a = normalise(pts, "max_abs")
    assert np.abs(a).max() == pytest.approx(1.0) and np.abs(a.mean(axis=0)).max() < 1e-9
    b = normalise(pts, "mean_distance")
    assert np.abs(b).max() <= 1.0
    assert np.linalg.norm(b, axis=1).mean() == pytest.approx(0.5, abs=0.01)  # few clipped


def test_preprocess_end_to_end_and_empty_scan_error():
    rng = np.random.default_rng(3)
    pts, _ = _scene(rng)
    cloud = preprocess(pts, PreprocessConfig(), rng)
    assert cloud.shape == (4096, 3) and np.abs(cloud).max() <= 1.0
    with pytest.raises(ClprError, match="only 0 points left"):
        preprocess(pts[:12000][:0], PreprocessConfig(), rng, source="scan-7")
