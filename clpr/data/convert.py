"""Raw LiDAR scans (MulRan Ouster, KITTI Velodyne) -> PointNetVLAD-format clouds.

Each scan goes through ``clpr.data.preprocess.preprocess`` (the function the synthetic generator
uses too), and is written as ``<out>/<env>/<run>/pointcloud/<timestamp_us>.bin`` with
``pointcloud_locations.csv`` (timestamp, northing, easting) and ``sources.csv`` (which raw file
each cloud came from). Scans are processed by a pool of worker processes, each with one BLAS
thread (the synthetic generator measured 2x from that on 2 cores). The random state of a scan's
preprocessing (RANSAC hypotheses, padding duplicates) depends only on its run and index, so the
output does not depend on the number of workers.
"""

from __future__ import annotations

import csv
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from clpr.data import pointnetvlad as pnv
from clpr.data.preprocess import RAW_SCAN_PREPROCESS, PreprocessConfig, preprocess
from clpr.errors import ClprError
from clpr.io.workers import worker_results

CLOUD_FOLDER = "pointcloud"
LOCATIONS_CSV = "pointcloud_locations.csv"
SOURCES_CSV = "sources.csv"


@dataclass(frozen=True)
class RawScan:
    source: Path  # the raw scan file
    timestamp_us: int
    position: tuple[float, float]  # [northing, easting] metres (dataset convention)


def read_float32_xyzi(path: Path) -> np.ndarray:
    """A raw ``.bin`` scan of float32 (x, y, z, intensity) rows (MulRan Ouster, KITTI)."""
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise ClprError(f"{path}: scan file not found") from None
    if len(raw) == 0 or len(raw) % 16:
        raise ClprError(
            f"{path}: {len(raw)} bytes is not a whole number of float32 (x, y, z, i) rows "
            "(16 bytes each); the file is truncated or of another format"
        )
    return np.frombuffer(raw, dtype="<f4").reshape(-1, 4)


def _scan_rng(seed: int, env: str, run: str, index: int) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(env.encode()), zlib.crc32(run.encode()), index])


_JOB: dict = {}


def _init(cfg: PreprocessConfig, seed: int, env: str, run: str, reader=None) -> None:
    _JOB.update(cfg=cfg, seed=seed, env=env, run=run, reader=reader or read_float32_xyzi)


def is_cloud(points: np.ndarray) -> bool:
    """Already a model input (a clpr / PointNetVLAD cloud): (4096, 3), finite, inside [-1, 1]."""
    return (
        points.shape == (pnv.NUM_POINTS, 3)
        and bool(np.isfinite(points).all())
        and float(np.abs(points).max()) <= 1.0 + 1e-6
    )


def _convert(item: tuple[int, RawScan]) -> tuple[int, np.ndarray]:
    index, scan = item
    points = _JOB["reader"](scan.source)
    if _JOB["reader"] is not read_float32_xyzi and is_cloud(points):
        return index, np.asarray(points, np.float64)  # e.g. a PointNetVLAD .bin: kept as it is
    rng = _scan_rng(_JOB["seed"], _JOB["env"], _JOB["run"], index)
    return index, preprocess(points, _JOB["cfg"], rng, source=str(scan.source))


def convert_run(
    scans: list[RawScan],
    out: Path,
    env: str,
    run: str,
    cfg: PreprocessConfig = RAW_SCAN_PREPROCESS,
    seed: int = 0,
    *,
    workers: int = 2,
    progress: bool = True,
    reader=None,
) -> Path:
    """Write one run's clouds and CSVs under ``out/env/run``; returns that folder. ``reader``:
    a scan file's points (default: float32 (x, y, z, intensity) ``.bin`` rows; a picklable
    function, it runs in the worker processes)."""
    if not scans:
        raise ClprError(f"{env}/{run}: no scans to convert")
    stamps = np.array([s.timestamp_us for s in scans], dtype=np.int64)
    if len(np.unique(stamps)) != len(stamps):
        raise ClprError(f"{env}/{run}: two scans have the same timestamp (microseconds)")
    folder = Path(out) / env / run / CLOUD_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    items = list(enumerate(scans))
    quiet = None if progress else True  # None: a bar on a terminal only, quiet in logs
    bar = tqdm(total=len(items), desc=f"prepare {env}/{run}", unit="scan", disable=quiet)
    init = (cfg, seed, env, run, reader)
    with worker_results(_convert, items, workers, _init, init, 8) as results:
        try:
            for index, cloud in results:
                pnv.write_cloud(folder / f"{scans[index].timestamp_us}.bin", cloud)
                bar.update()
        finally:
            bar.close()
    positions = np.array([s.position for s in scans], dtype=np.float64)
    pnv.write_locations(folder.parent / LOCATIONS_CSV, stamps, positions)
    with (folder.parent / SOURCES_CSV).open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["timestamp", "source"])
        writer.writerows([s.timestamp_us, str(s.source)] for s in scans)
    return folder.parent


def read_number_table(
    path: Path, columns: int, what: str, stamped: bool = False
) -> tuple[np.ndarray | None, np.ndarray]:
    """Rows of ``columns`` numbers (comma- or space-separated; a text header line is skipped),
    with the row number in every error. ``stamped``: the first column is an integer timestamp
    (nanoseconds do not fit a float64 exactly), returned apart as int64."""
    if not Path(path).is_file():
        raise ClprError(f"{path}: {what} not found")
    stamps, rows = [], []
    with Path(path).open() as handle:
        for line_no, line in enumerate(handle, start=1):
            fields = line.replace(",", " ").split()
            if not fields:
                continue
            try:
                stamp = int(fields[0]) if stamped else None
                values = [float(f) for f in fields[1 if stamped else 0 :]]
            except ValueError:
                if line_no == 1:
                    continue  # a header line
                raise ClprError(f"{path}: row {line_no}: non-numeric value ({what})") from None
            if len(fields) != columns:
                raise ClprError(
                    f"{path}: row {line_no}: {len(fields)} values, expected {columns} ({what})"
                )
            if not np.isfinite(values).all():
                raise ClprError(f"{path}: row {line_no}: non-finite value ({what})")
            stamps.append(stamp)
            rows.append(values)
    if not rows:
        raise ClprError(f"{path}: {what} has no rows")
    table = np.array(rows, dtype=np.float64)
    return (np.array(stamps, dtype=np.int64) if stamped else None), table


def files_of_rows(
    rows_file: Path, names: list[str], folder: Path, key: str, rows: str, kind: str
) -> list[Path]:
    """The ``<name>.bin`` of every row of ``rows_file`` in ``folder``, in row order. A row
    without its file, or a file without a row, is refused in one line naming ``rows_file``
    (``key``: what a row's name is, ``rows``: what the rows are, ``kind``: what a file is)."""
    files = {p.stem: p for p in folder.glob("*.bin")}
    missing = [n for n in names if n not in files]
    if missing:
        raise ClprError(
            f"{rows_file}: row for {key} {missing[0]} has no {kind} "
            f"{folder / (missing[0] + '.bin')} ({len(missing)} missing in all)"
        )
    if len(files) > len(names):
        orphan = sorted(set(files) - set(names))[0]
        raise ClprError(
            f"{rows_file}: {len(names)} {rows} for {len(files)} {kind}s in {folder} "
            f"({files[orphan].name} has no row)"
        )
    return [files[n] for n in names]
