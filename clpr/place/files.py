"""File helpers of ``clpr index`` / ``clpr locate``: scan lists and position tables."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from clpr.errors import ClprError
from clpr.place.scans import SUFFIXES


def expand_scans(items: list[Path]) -> list[Path]:
    """Files as given; a folder stands for its scan files (sorted by name)."""
    out = []
    for item in map(Path, items):
        if item.is_dir():
            found = sorted(p for p in item.iterdir() if p.suffix.lower() in SUFFIXES)
            if not found:
                raise ClprError(f"{item}: folder has no {'/'.join(SUFFIXES)} scans")
            out += found
        elif item.is_file():
            out.append(item)
        else:
            raise ClprError(f"{item}: scan file not found")
    return out


def read_positions(csv_path: Path, scans: list[Path]) -> np.ndarray:
    """(N, 2) positions of ``scans`` from a CSV with a key column (``scan``: file name or stem,
    or ``timestamp``: the stem, as in PointNetVLAD's location CSVs) and ``northing,easting`` (or
    ``x,y``) columns. Every scan must have a row."""
    if not csv_path.is_file():
        raise ClprError(f"{csv_path}: positions CSV not found")
    with csv_path.open(newline="") as handle:
        reader = csv.reader(handle)
        header = [h.strip() for h in next(reader, [])]
        key = next((c for c in ("scan", "timestamp") if c in header), None)
        pair = next(
            (p for p in (("northing", "easting"), ("x", "y")) if set(p) <= set(header)), None
        )
        if key is None or pair is None:
            raise ClprError(
                f"{csv_path}: needs a 'scan' or 'timestamp' column and 'northing,easting' or "
                f"'x,y' columns; header is {header}"
            )
        cols = [header.index(key), header.index(pair[0]), header.index(pair[1])]
        table = {}
        for line_no, row in enumerate(reader, start=2):
            if not row:
                continue
            try:
                name, a, b = row[cols[0]].strip(), float(row[cols[1]]), float(row[cols[2]])
            except (IndexError, ValueError):
                raise ClprError(
                    f"{csv_path}: row {line_no}: missing or non-numeric value"
                ) from None
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ClprError(f"{csv_path}: row {line_no}: non-finite position")
            table[Path(name).stem if key == "scan" else name] = (a, b)
    missing = [s for s in scans if s.stem not in table]
    if missing:
        raise ClprError(f"{csv_path}: no row for scan {missing[0]} ({len(missing)} in all)")
    return np.array([table[s.stem] for s in scans], dtype=np.float64)
