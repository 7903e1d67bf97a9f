import numpy as np

from clpr.eval.handcrafted import random_descriptors, ring_height


def test_ring_height_is_yaw_invariant_and_translation_sensitive():
    rng = np.random.default_rng(0)
    cloud = rng.uniform(-1, 1, (1, 4096, 3)) * [1, 0.5, 0.3]
    a = np.radians(73)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    d0, d1 = ring_height(cloud), ring_height(cloud @ rot.T)
    shifted = ring_height(np.clip(cloud + [0.4, 0, 0], -1, 1))
    assert d0.shape == (1, 128)
    # rotation only moves points within their ring (up to bin-edge rounding)
    assert np.linalg.norm(d0 - d1) < 1e-6 + 0.02
    assert np.linalg.norm(d0 - shifted) > 0.2


def test_random_descriptors_are_seeded():
    assert np.array_equal(random_descriptors(3, 8, seed=1), random_descriptors(3, 8, seed=1))


def test_descriptors_are_functions_of_their_input():
    rng = np.random.default_rng(1)
    clouds = rng.uniform(-1, 1, (3, 4096, 3))
    d = ring_height(clouds)
    np.testing.assert_array_equal(d, ring_height(clouds.copy()))  # same input, same descriptor
    assert all(np.linalg.norm(d[i] - d[j]) > 1e-3 for i in range(3) for j in range(i))
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-5)
    a, b = random_descriptors(3, 8, seed=1), random_descriptors(3, 8, seed=2)
    assert not np.allclose(a, b) and not np.allclose(a[0], a[1])
