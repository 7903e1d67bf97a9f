import math

import numpy as np
import pytest
import torch

from clpr.data.layout import OXFORD_THRESHOLDS
from clpr.data.pointnetvlad import RunScans
from clpr.data.tuples import build_training_set
from clpr.training.augment import AugmentConfig, augment_batch, augment_cloud
from clpr.training.batches import make_batch


def _clouds(b=4, n=4096, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(b, n, 3, generator=g) * 1.6 - 0.8


def test_per_cloud_augmentation_changes_points_but_keeps_shape_and_range():
    cloud = _clouds(1)[0]
    out = augment_cloud(cloud, AugmentConfig(erase_prob=1.0), torch.Generator().manual_seed(1))
    assert out.shape == cloud.shape and out.abs().max() <= 1.0
    moved = (out - cloud).norm(dim=1)
    assert (moved > 0).float().mean() > 0.99  # jitter + translation touch every point
    # removed/erased points are duplicates of kept ones, never zeros at the origin
    assert not (out.abs().sum(dim=1) == 0).any()
    assert len(torch.unique(out, dim=0)) < len(out)


def test_batch_augmentation_rotates_within_five_degrees():
    clouds = _clouds(2)
    cfg = AugmentConfig(
        jitter_sigma=0, remove_max_share=0, translate_sigma=0, erase_prob=0, flip_prob=0
    )
    out = augment_batch(clouds, cfg, torch.Generator().manual_seed(3))
    inside = (clouds.abs() < 0.75).all(dim=2)  # away from the clamp at the border
    a0 = torch.atan2(clouds[..., 1], clouds[..., 0])[inside]
    a1 = torch.atan2(out[..., 1], out[..., 0])[inside]
    delta = torch.remainder(a1 - a0 + math.pi, 2 * math.pi) - math.pi
    assert delta.std() < 1e-4 and 0 < abs(float(delta.mean())) <= math.radians(5.0)
    torch.testing.assert_close(out[..., 2], clouds[..., 2])  # yaw leaves height unchanged


def test_augmentation_is_reproducible_from_the_generator():
    cfg = AugmentConfig()
    a = augment_batch(_clouds(), cfg, torch.Generator().manual_seed(7))
    b = augment_batch(_clouds(), cfg, torch.Generator().manual_seed(7))
    torch.testing.assert_close(a, b)


def test_data_pipeline_applies_augmentation_unlike_incloud():
    """InCloud's per-cloud transform never ran (passed as image_path); clpr's does."""
    positions = [[0, 0], [3, 0], [100, 0], [103, 0]]
    run = RunScans(
        "r", [f"e/{i}.bin" for i in range(4)], np.arange(4), np.asarray(positions, float)
    )
    ts = build_training_set("e", [run], OXFORD_THRESHOLDS)
    clouds = _clouds(4).numpy()
    ids = np.array([0, 1, 2, 3])
    plain = make_batch(ts, clouds, ids)
    augmented = make_batch(ts, clouds, ids, AugmentConfig(), torch.Generator().manual_seed(0))
    assert torch.equal(plain.clouds, torch.from_numpy(clouds))
    assert not torch.allclose(augmented.clouds, plain.clouds)
    off = make_batch(ts, clouds, ids, AugmentConfig(enabled=False), torch.Generator())
    assert torch.equal(off.clouds, plain.clouds)
    with pytest.raises(ValueError, match="needs a torch.Generator"):
        make_batch(ts, clouds, ids, AugmentConfig())
