"""``--preprocess incloud``: InCloud's MulRan pre-process.py step by step, on a hand-made scan
whose every step has a known effect (3-D crop, plane inliers on both sides, no voxel pass under
4096 points, distinct padding, x/y centring only, /1000)."""

import numpy as np
import pytest

from clpr.data.preprocess import INCLOUD_PREPROCESS, preprocess
from clpr.data.preprocess_incloud import preprocess_incloud, segment_plane, voxel_down_sample
from clpr.errors import ClprError


def _scan(rng, n_ground=1500, n_objects=3000, ground_noise=0.05):
    ground = np.column_stack(
        [rng.uniform(-20, 20, n_ground), rng.uniform(-20, 20, n_ground), np.full(n_ground, -1.7)]
    )
    ground[:, 2] += rng.uniform(-ground_noise, ground_noise, n_ground)  # both sides of the plane
    objects = np.column_stack(
        [rng.uniform(2, 10, n_objects), rng.uniform(-5, 5, n_objects), rng.uniform(0, 3, n_objects)]
    )
    far_up = np.array([[20.0, 0.0, 16.0]])  # 2-D range 20 m (kept by a disc), 3-D 25.6 m: cut
    near = np.array([[0.05, 0.0, 0.0]])  # r < 0.1: cut
    return np.vstack([ground, objects, far_up, near])


def test_incloud_range_plane_and_sphere_steps():
    raw = _scan(np.random.default_rng(0))
    out = preprocess_incloud(raw, np.random.default_rng(1))
    assert out.shape == (4096, 3)
    xyz = out * 1000.0  # step 7 undone
    # step 2: every ground point (within 0.05 m of z = -1.7, above and below) is a plane inlier
    assert not np.any(xyz[:, 2] < -1.0)
    # step 3: the 3-D sphere cuts the point 25.6 m away that a 2-D 25 m disc would keep
    assert not np.any(np.isclose(xyz[:, 2], 16.0))
    # step 4: 3000 points <= 4096, so no voxel pass at all: the object points themselves
    unique = np.unique(np.round(xyz, 9), axis=0)
    assert len(unique) == 3000
    objects = raw[1500:4500].copy()
    centre = np.concatenate([objects, objects[:0]])  # (the padded mean is checked below)
    assert np.allclose(np.sort(unique[:, 2]), np.sort(centre[:, 2]))  # z untouched (no centring)


def test_incloud_padding_without_replacement_and_centring():
    rng = np.random.default_rng(3)
    raw = _scan(rng, n_objects=3000)  # 3000 object points: padded with 1096 distinct ones
    out = preprocess_incloud(raw, np.random.default_rng(1))
    xyz = out * 1000.0
    _, counts = np.unique(np.round(xyz, 9), axis=0, return_counts=True)
    assert len(counts) == 3000 and counts.max() == 2 and (counts == 2).sum() == 1096
    assert np.allclose(xyz[:, :2].mean(axis=0), 0.0, atol=1e-9)  # x, y centred on the mean
    assert xyz[:, 2].mean() > 1.0  # z keeps its offset (objects 0..3 m): not centred
    assert np.abs(out).max() < 0.03  # divided by 1000: a 25 m crop ends within 0.025
    too_few = _scan(rng, n_objects=1000)  # 1000 < 2048: InCloud's padding would fail
    with pytest.raises(ClprError, match="needs at least 2048"):
        preprocess_incloud(too_few, np.random.default_rng(1), source="x.bin")


def test_incloud_voxel_passes_grow_by_a_centimetre_from_0_3_m():
    rng = np.random.default_rng(5)
    dense = np.column_stack([rng.uniform(2, 12, 30000), rng.uniform(-6, 6, 30000),
                             rng.uniform(0, 3, 30000)])  # fmt: skip
    out = preprocess_incloud(dense, np.random.default_rng(1)) * 1000.0
    # the reading of the script: its plane (the same RANSAC draws), the 25 m sphere, then
    # downsample the current cloud at 0.30, 0.31, ... while > 4096
    cloud = dense[~segment_plane(dense, np.random.default_rng(1))]
    assert 0 < len(dense) - len(cloud) < 10000  # a slab of the box is taken for the "ground"
    voxel = 0.3
    while len(cloud) > 4096:
        cloud = voxel_down_sample(cloud, voxel)
        voxel += 0.01
    assert len(cloud) <= 4096
    got = np.unique(np.round(out, 6), axis=0)  # the padding's duplicates fold away
    want = np.unique(np.round(cloud, 6), axis=0)
    assert got.shape == want.shape
    # the script centres x, y after padding (over 4096 points): the same points up to that shift
    shift = got.mean(axis=0) - want.mean(axis=0)
    assert abs(shift[2]) < 1e-5 and np.allclose(got - shift, want, atol=1e-5)


def test_the_recipe_is_chosen_by_the_config():
    raw = _scan(np.random.default_rng(0), n_objects=3000)
    a = preprocess(raw, INCLOUD_PREPROCESS, np.random.default_rng(1))
    b = preprocess_incloud(raw, np.random.default_rng(1))
    assert np.array_equal(a, b)
