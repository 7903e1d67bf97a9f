"""Handcrafted, training-free global descriptors: the difficulty floor next to learned models.

``ring_height``: a Scan-Context-style polar occupancy made rotation invariant (the ring key of
Scan Context, extended with height): for each of R rings the histogram of point heights over H
bins, normalised per cloud. Yaw changes between revisits do not affect it, translation does.
"""

from __future__ import annotations

import numpy as np


def ring_height(clouds: np.ndarray, rings: int = 16, heights: int = 8) -> np.ndarray:
    """(B, N, 3) clouds in [-1, 1] -> (B, rings * heights) float32, L2-normalised."""
    clouds = np.asarray(clouds, np.float64)
    radius = np.hypot(clouds[..., 0], clouds[..., 1])
    r_bin = np.clip((radius * rings).astype(int), 0, rings - 1)
    z = clouds[..., 2]
    z_bin = np.clip(((z + 1.0) / 2.0 * heights).astype(int), 0, heights - 1)
    cell = r_bin * heights + z_bin  # (B, N)
    batch = np.arange(len(clouds))[:, None]
    flat = (batch * rings * heights + cell).ravel()
    hist = np.bincount(flat, minlength=len(clouds) * rings * heights).reshape(len(clouds), -1)
    hist = np.sqrt(hist)  # Hellinger-style: dampens dense near-sensor rings
    hist /= np.maximum(np.linalg.norm(hist, axis=1, keepdims=True), 1e-12)
    return hist.astype(np.float32)


def random_descriptors(num: int, dim: int = 256, seed: int = 0) -> np.ndarray:
    """Chance level: descriptors that ignore the scan."""
    return np.random.default_rng(seed).standard_normal((num, dim)).astype(np.float32)
