"""Continual metrics, checked on InCloud's example matrix (eval/metrics.py) and toy cases."""

import numpy as np
import pytest

from clpr.eval.continual import (
    forgetting,
    forgetting_per_env,
    introduced_at,
    mean_final_recall,
    mean_incremental_recall,
)

nan = np.nan
INCLOUD = np.array(
    [
        [93.8, nan, nan, nan],
        [84.10, 81.07, nan, nan],
        [83.92, 77.28, 82.67, nan],
        [82.94, 68.04, 76.66, 95.75],
    ]
)


def test_incloud_example_matrix():
    assert introduced_at(INCLOUD).tolist() == [0, 1, 2, 3]
    assert mean_final_recall(INCLOUD) == pytest.approx((82.94 + 68.04 + 76.66 + 95.75) / 4)
    np.testing.assert_allclose(forgetting_per_env(INCLOUD)[:3], [10.86, 13.03, 6.01])
    assert np.isnan(forgetting_per_env(INCLOUD)[3])
    assert forgetting(INCLOUD) == pytest.approx((10.86 + 13.03 + 6.01) / 3)
    # On a monotonically falling matrix the legacy formula agrees.
    assert forgetting(INCLOUD, legacy=True) == pytest.approx(forgetting(INCLOUD))


def test_legacy_forgetting_skips_the_step_after_introduction():
    r = np.array([[70.0, nan], [90.0, 50.0], [60.0, 80.0]])
    # Standard: env 0 peak over steps 0..1 is 90 -> F = 30. InCloud's tracker misses step 1:
    # max(70, 60) - 60 = 10.
    assert forgetting_per_env(r)[0] == pytest.approx(30.0)
    assert forgetting_per_env(r, legacy=True)[0] == pytest.approx(10.0)


def test_forgetting_counts_every_step_and_can_be_negative():
    r = np.array([[50.0, nan], [60.0, 40.0], [70.0, 45.0]])
    assert forgetting_per_env(r).tolist()[0] == pytest.approx(-10.0)  # backward transfer
    assert forgetting_per_env(r)[1] == pytest.approx(-5.0)


def test_mean_incremental_recall():
    r = np.array([[80.0, nan], [60.0, 90.0]])
    assert mean_incremental_recall(r) == pytest.approx((80 + 75) / 2)


def test_single_step_has_no_forgetting():
    assert np.isnan(forgetting(np.array([[88.0]])))
    with pytest.raises(ValueError):
        mean_final_recall(np.array([1.0, 2.0]))
