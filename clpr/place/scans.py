"""Scan files a user has -> the model's input: a (4096, 3) cloud in [-1, 1].

* PointNetVLAD ``.bin`` (float64, exactly 4096 x 3, already preprocessed): used as is.
* KITTI / MulRan ``.bin`` (float32 x, y, z, intensity rows), ``.npy`` ((N, 3) or (N, >=4)) and
  ``.pcd``: raw sensor-frame points, preprocessed exactly as ``clpr prepare mulran|kitti`` does
  (``clpr.data.preprocess``), so a database built from raw scans matches the training data.
  An ``.npy`` that already is a (4096, 3) cloud inside [-1, 1] is used as is.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from clpr.data import pointnetvlad as pnv
from clpr.data.convert import is_cloud, read_float32_xyzi
from clpr.data.preprocess import RAW_SCAN_PREPROCESS, PreprocessConfig, preprocess
from clpr.errors import ClprError
from clpr.place.pcd import read_pcd

SUFFIXES = (".bin", ".npy", ".pcd")


def raw_points(path: Path) -> np.ndarray:
    """The points stored in a scan file, as they are (no preprocessing)."""
    suffix = path.suffix.lower()
    if suffix == ".bin":
        if path.is_file() and path.stat().st_size == pnv.NUM_POINTS * 3 * 8:
            return pnv.read_cloud(path).astype(np.float64)  # validated PointNetVLAD cloud
        return read_float32_xyzi(path)[:, :3].astype(np.float64)
    if suffix == ".npy":
        try:
            array = np.load(path, allow_pickle=False)
        except FileNotFoundError:
            raise ClprError(f"{path}: scan file not found") from None
        except ValueError as exc:
            raise ClprError(f"{path}: not a numeric .npy array ({exc})") from None
        if array.ndim != 2 or array.shape[1] < 3 or array.dtype.kind not in "fiu":
            raise ClprError(
                f"{path}: expected an (N, 3) or (N, >=4) numeric array, got {array.shape}"
            )
        return array[:, :3].astype(np.float64)
    if suffix == ".pcd":
        return read_pcd(path)
    raise ClprError(f"{path}: unknown scan format '{suffix}'; use {', '.join(SUFFIXES)}")


def load_scan(path: str | Path, cfg: PreprocessConfig = RAW_SCAN_PREPROCESS) -> np.ndarray:
    """A scan file -> float32 (4096, 3) model input (preprocessed when it is a raw scan).
    The preprocessing's random draws are seeded by the file stem: the same scan always gives
    the same cloud."""
    path = Path(path)
    points = raw_points(path)
    if is_cloud(points):
        return points.astype(np.float32)
    rng = np.random.default_rng(zlib.crc32(path.stem.encode()))
    return preprocess(points, cfg, rng, source=str(path)).astype(np.float32)
