"""The PointNetVLAD ``benchmark_datasets`` format (Oxford RobotCar and In-house).

Layout: ``<root>/<env>/<run>/<cloud_folder>/<timestamp>.bin`` with one CSV per run and folder,
``<root>/<env>/<run>/<csv_name>``, holding ``timestamp,northing,easting`` (metres, UTM). Each
``.bin`` is raw little-endian float64, exactly 4096 x 3, no header, coordinates in [-1, 1]; the
file name is the integer timestamp. clpr's synthetic benchmark writes this same format.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clpr.errors import ClprError

NUM_POINTS = 4096
CLOUD_BYTES = NUM_POINTS * 3 * 8  # one .bin: 4096 x 3 float64
CSV_COLUMNS = ("timestamp", "northing", "easting")
# Coordinates are normalised to [-1, 1]; allow float rounding of a value written as exactly 1.
_RANGE_TOL = 1e-6


def read_cloud(path: str | Path, num_points: int = NUM_POINTS) -> np.ndarray:
    """Read one cloud as a float32 ``(num_points, 3)`` array, validating size, finiteness, range."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ClprError(f"{path}: scan file not found") from None
    expected = num_points * 3 * 8
    if len(raw) != expected:
        raise ClprError(
            f"{path}: expected {expected} bytes ({num_points}x3 float64), got {len(raw)}"
            f" ({len(raw) / 24:.1f} points); the file is truncated or not a PointNetVLAD cloud"
        )
    cloud = np.frombuffer(raw, dtype="<f8").reshape(num_points, 3)
    validate_cloud(cloud, path)
    return cloud.astype(np.float32)


def read_clouds(root: str | Path, rel_paths: list[str]) -> np.ndarray:
    """Several clouds under ``root`` as one float32 ``(len, 4096, 3)`` array."""
    return np.stack([read_cloud(Path(root) / rel) for rel in rel_paths])


def validate_cloud(cloud: np.ndarray, source: str | Path) -> None:
    """Raise a one-line error for NaN/inf, out-of-range or all-zero clouds."""
    finite = np.isfinite(cloud)
    if not finite.all():
        row = int(np.argwhere(~finite)[0, 0])
        raise ClprError(f"{source}: non-finite coordinate at point {row}")
    peak = float(np.abs(cloud).max()) if cloud.size else 0.0
    if peak > 1.0 + _RANGE_TOL:
        raise ClprError(
            f"{source}: coordinate {peak:.3f} outside [-1, 1]; the cloud is not normalised"
        )
    if peak == 0.0:
        raise ClprError(f"{source}: all points are zero (empty scan)")


def write_cloud(path: str | Path, cloud: np.ndarray) -> None:
    """Write a ``(4096, 3)`` cloud as raw float64 (callers write inside a staging dir)."""
    cloud = np.asarray(cloud, dtype="<f8")
    if cloud.shape != (NUM_POINTS, 3):
        raise ValueError(f"PointNetVLAD clouds are ({NUM_POINTS}, 3), got {cloud.shape}")
    validate_cloud(cloud, path)
    Path(path).write_bytes(cloud.tobytes())


@dataclass(frozen=True)
class RunLocations:
    """The rows of one run's location CSV, in file order."""

    csv_path: Path
    timestamps: np.ndarray  # (N,) int64, the scan file stems
    positions: np.ndarray  # (N, 2) float64, [northing, easting] in metres


def read_locations(csv_path: str | Path) -> RunLocations:
    """Read ``timestamp,northing,easting`` with row-numbered errors for every malformed line."""
    csv_path = Path(csv_path)
    if not csv_path.is_file():
        raise ClprError(f"{csv_path}: location CSV not found")
    with csv_path.open(newline="") as handle:
        reader = csv.reader(handle)
        header = [h.strip() for h in next(reader, [])]
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            raise ClprError(
                f"{csv_path}: missing column(s) {', '.join(missing)}; header is {header}"
            )
        cols = [header.index(c) for c in CSV_COLUMNS]
        stamps, pos = [], []
        for line_no, row in enumerate(reader, start=2):
            if not row:
                continue
            stamps.append(_parse_timestamp(row, cols[0], csv_path, line_no))
            pos.append(
                [
                    _parse_float(row, c, csv_path, line_no, CSV_COLUMNS[k + 1])
                    for k, c in enumerate(cols[1:])
                ]
            )
    timestamps = np.asarray(stamps, dtype=np.int64)
    _refuse_duplicates(timestamps, csv_path)
    return RunLocations(csv_path, timestamps, np.asarray(pos, dtype=np.float64).reshape(-1, 2))


def _field(row: list[str], col: int, path: Path, line_no: int, name: str) -> str:
    if col >= len(row):
        raise ClprError(f"{path}: row {line_no}: missing value for '{name}'")
    return row[col].strip()


def _parse_float(row: list[str], col: int, path: Path, line_no: int, name: str) -> float:
    text = _field(row, col, path, line_no, name)
    try:
        value = float(text)
    except ValueError:
        raise ClprError(f"{path}: row {line_no}: non-numeric {name} '{text}'") from None
    if not math.isfinite(value):
        raise ClprError(f"{path}: row {line_no}: non-finite {name} '{text}'")
    return value


def _parse_timestamp(row: list[str], col: int, path: Path, line_no: int) -> int:
    text = _field(row, col, path, line_no, "timestamp")
    try:
        return int(text)
    except ValueError:
        try:  # some exports write integral timestamps as floats ("1400000000000000.0")
            value = float(text)
        except ValueError:
            raise ClprError(f"{path}: row {line_no}: non-numeric timestamp '{text}'") from None
        if not value.is_integer():
            raise ClprError(
                f"{path}: row {line_no}: timestamp '{text}' is not an integer"
            ) from None
        return int(value)


def _refuse_duplicates(timestamps: np.ndarray, path: Path) -> None:
    uniq, counts = np.unique(timestamps, return_counts=True)
    if (counts > 1).any():
        raise ClprError(f"{path}: duplicated timestamp {int(uniq[counts > 1][0])}")


def write_locations(csv_path: str | Path, timestamps: np.ndarray, positions: np.ndarray) -> None:
    """Write a location CSV (not atomic: callers write inside a staging dir)."""
    with Path(csv_path).open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for t, (n, e) in zip(timestamps, positions):
            writer.writerow([int(t), f"{n:.6f}", f"{e:.6f}"])


@dataclass(frozen=True)
class RunScans:
    """One run's scans that have both a CSV row and a ``.bin`` file."""

    run: str
    rel_paths: list[str]  # relative to the dataset root, e.g. "urban/run_00/pointcloud_20m/123.bin"
    timestamps: np.ndarray  # (N,) int64
    positions: np.ndarray  # (N, 2) float64


def list_run(root: Path, env: str, run: str, cloud_folder: str, csv_name: str) -> RunScans:
    """Match a run's CSV rows to its ``.bin`` files; missing files or orphan scans are errors."""
    run_dir = root / env / run
    folder = run_dir / cloud_folder
    if not folder.is_dir():
        raise ClprError(f"{folder}: scan folder not found (expected {env}/{run}/{cloud_folder}/)")
    locations = read_locations(run_dir / csv_name)
    files = {p.stem: p for p in folder.glob("*.bin")}
    if not files:
        raise ClprError(f"{folder}: run folder has no .bin scans")
    names = [str(t) for t in locations.timestamps]
    missing = [n for n in names if n not in files]
    if missing:
        raise ClprError(
            f"{locations.csv_path}: row for timestamp {missing[0]} has no scan "
            f"{folder / (missing[0] + '.bin')} ({len(missing)} missing in all)"
        )
    orphans = sorted(set(files) - set(names))
    if orphans:
        raise ClprError(
            f"{files[orphans[0]]}: scan has no row in {locations.csv_path} "
            f"({len(orphans)} such scans)"
        )
    rel = [f"{env}/{run}/{cloud_folder}/{n}.bin" for n in names]
    return RunScans(run, rel, locations.timestamps, locations.positions)
