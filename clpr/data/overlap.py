"""HeLiPR's overlap ground truth, read once at preparation and kept per environment (one owner:
this module reads and writes ``<env root>/<env>/overlap.npz``).

HeLiPR-Place-Recognition ships one square matrix per location,
``data_overlap/overlap_matrix_validation_<Location>.txt`` (whitespace-separated, no header):
entry (i, j) is the overlap of scans i and j, indexed over every ``<Location><NN>-<Sensor>``
folder of the location in sorted name order, each folder's scans in ``trajectory.csv`` row order
(``generate_test_sets.py``: ``bin_idx``; LoGG3D-Net's ``folder_indices_Town``). A database scan
is a true match of a query when their overlap exceeds 0.5. The matrix is read row by row: it has
~19 k rows of ~19 k values (gigabytes of text) for one location.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clpr.data.records import Neighbours
from clpr.errors import ClprError
from clpr.io.atomic import atomic_write

OVERLAP_FILE = "overlap.npz"
TRUE_MATCH_OVERLAP = 0.5
SCHEMA = "clpr.helipr-overlap/1"


@dataclass(frozen=True)
class OverlapTruth:
    """One environment's test scans in the location's matrix: per run, its scans' timestamps
    (us) and matrix indices; and, per scan (runs concatenated), the matrix indices of every scan
    it overlaps by more than 0.5 (other sensors' included)."""

    location: str
    runs: list[str]
    timestamps: list[np.ndarray]
    matrix_index: list[np.ndarray]
    positives: Neighbours

    def run_positives(self, run: int) -> Neighbours:
        start = sum(len(t) for t in self.timestamps[:run])
        rows = [self.positives[start + i] for i in range(len(self.timestamps[run]))]
        return Neighbours.from_lists(rows)


def read_overlap_rows(path: Path, size: int, wanted: np.ndarray) -> dict[int, np.ndarray]:
    """``{row: columns with overlap > 0.5}`` for the ``wanted`` rows of a ``size`` x ``size``
    matrix; a short or long file, a row of another length or a non-finite value is refused."""
    if not path.is_file():
        raise ClprError(f"{path}: overlap matrix not found (HeLiPR's data_overlap/ folder)")
    keep, found, rows = set(int(r) for r in wanted), {}, 0
    with path.open() as handle:
        for line_no, line in enumerate(handle, start=1):
            if not line.strip():
                continue
            rows += 1
            if rows > size:
                raise ClprError(f"{path}: more than {size} rows; expected {size} (its scans)")
            if rows - 1 not in keep:
                continue
            values = np.array(line.split(), dtype=np.float64)
            if len(values) != size:
                raise ClprError(f"{path}: row {line_no}: {len(values)} values, expected {size}")
            if not np.isfinite(values).all():
                raise ClprError(f"{path}: row {line_no}: non-finite value")
            found[rows - 1] = np.flatnonzero(values > TRUE_MATCH_OVERLAP)
    if rows != size:
        raise ClprError(
            f"{path}: {rows} rows, expected {size} (the trajectory rows of the location's folders)"
        )
    return found


def save_overlap(path: Path, truth: OverlapTruth) -> None:
    arrays = {
        "schema": np.array(SCHEMA),
        "location": np.array(truth.location),
        "runs": np.array(truth.runs),
        "indptr": truth.positives.indptr,
        "indices": truth.positives.indices,
    }
    for k, (t, m) in enumerate(zip(truth.timestamps, truth.matrix_index)):
        arrays[f"timestamps_{k}"], arrays[f"matrix_index_{k}"] = t, m
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as handle:
        np.savez(handle, **arrays)


def load_overlap(path: Path) -> OverlapTruth:
    if not Path(path).is_file():
        raise ClprError(f"{path}: HeLiPR overlap truth not found; re-run clpr prepare helipr")
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["schema"]) != SCHEMA:
                raise ClprError(f"{path}: not a clpr HeLiPR overlap file ({data['schema']})")
            runs = [str(r) for r in data["runs"]]
            timestamps = [data[f"timestamps_{k}"] for k in range(len(runs))]
            index = [data[f"matrix_index_{k}"] for k in range(len(runs))]
            positives = Neighbours(data["indptr"], data["indices"])
            location = str(data["location"])
    except KeyError as exc:
        raise ClprError(f"{path}: missing key {exc}; re-run clpr prepare helipr") from None
    except (OSError, ValueError) as exc:
        raise ClprError(f"{path}: unreadable ({exc}); re-run clpr prepare helipr") from None
    if len(positives) != sum(len(t) for t in timestamps):
        raise ClprError(
            f"{path}: {len(positives)} positive lists for {sum(len(t) for t in timestamps)} scans"
        )
    return OverlapTruth(location, runs, timestamps, index, positives)
