"""Test regions of the PointNetVLAD benchmark (``generate_test_sets.py``): squares of +-150 m
around fixed UTM points; a scan strictly inside one is a test query and is never trained on."""

from __future__ import annotations

import numpy as np

HALF_WIDTH_M = 150.0

# [northing, easting] centres, as published (PointNetVLAD generate_test_sets.py, p1..p10).
OXFORD_CENTRES = (
    (5735712.768124, 620084.402381),
    (5735611.299219, 620540.270327),
    (5735237.358209, 620543.094379),
    (5734749.303802, 619932.693364),
)
UNIVERSITY_CENTRES = (
    (363621.292362, 142864.19756),
    (364788.795462, 143125.746609),
    (363597.507711, 144011.414174),
)
RESIDENTIAL_CENTRES = (
    (360895.486453, 144999.915143),
    (362357.024536, 144894.825301),
    (361368.907155, 145209.663042),
)


def in_regions(positions: np.ndarray, centres, half_width: float = HALF_WIDTH_M) -> np.ndarray:
    """(N,) bool: position strictly inside any square ``centre +- half_width``."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    if not centres:
        return np.zeros(len(positions), dtype=bool)
    c = np.asarray(centres, dtype=np.float64)
    inside = np.abs(positions[:, None, :] - c[None, :, :]) < half_width
    return inside.all(axis=2).any(axis=1)
