"""Prepared records: training tuples and evaluation sets, as documented dataclasses.

Neighbour lists are stored CSR-style (``indptr``/``indices``) so that a 22k-scan Oxford training
set is a handful of arrays rather than 22k Python objects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clpr.data.layout import EvalStyle, Thresholds


@dataclass(frozen=True)
class Neighbours:
    """Variable-length integer lists in CSR form: ``indices[indptr[i]:indptr[i+1]]`` is row i."""

    indptr: np.ndarray  # (N + 1,) int64
    indices: np.ndarray  # (nnz,) int64, sorted within each row

    @staticmethod
    def from_lists(lists: list) -> "Neighbours":
        lengths = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
        indptr = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        flat = [np.sort(np.asarray(x, dtype=np.int64)) for x in lists]
        indices = np.concatenate(flat) if flat else np.zeros(0, np.int64)
        return Neighbours(indptr, indices.astype(np.int64))

    def __len__(self) -> int:
        return len(self.indptr) - 1

    def __getitem__(self, i: int) -> np.ndarray:
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    def counts(self) -> np.ndarray:
        return np.diff(self.indptr)


@dataclass(frozen=True)
class TrainingTuple:
    """One training scan, as InCloud's/MinkLoc3D's ``TrainingTuple``."""

    id: int
    timestamp: int
    rel_scan_filepath: str
    positives: np.ndarray  # indices within train_positive_m, excluding self
    non_negatives: np.ndarray  # indices within train_negative_m, including self
    position: np.ndarray  # (2,) [northing, easting] metres


@dataclass(frozen=True)
class TrainingSet:
    """All training scans of one environment; a scan's index is its id."""

    env: str
    thresholds: Thresholds
    rel_paths: list[str]
    timestamps: np.ndarray  # (N,) int64
    positions: np.ndarray  # (N, 2) float64 [northing, easting]
    positives: Neighbours  # within train_positive_m, self excluded
    non_negatives: Neighbours  # within train_negative_m, self included
    runs: np.ndarray  # (N,) int64 index into run_names
    run_names: list[str]

    def __len__(self) -> int:
        return len(self.rel_paths)

    def __getitem__(self, i: int) -> TrainingTuple:
        return TrainingTuple(
            i,
            int(self.timestamps[i]),
            self.rel_paths[i],
            self.positives[i],
            self.non_negatives[i],
            self.positions[i],
        )


@dataclass(frozen=True)
class EvalRun:
    """The test scans of one run (a database/query run, or a revisit sequence)."""

    name: str
    rel_paths: list[str]
    timestamps: np.ndarray  # (N,) int64, microseconds
    positions: np.ndarray  # (N, 2) float64

    def __len__(self) -> int:
        return len(self.rel_paths)


@dataclass(frozen=True)
class EvalSet:
    """Evaluation data of one environment.

    multi_session: ``matches[(q, d)]`` lists, for every scan of query run q, the indices in
    database run d within ``thresholds.test_m`` (PointNetVLAD's ``query_sets[q][i][d]``).
    single_session: ``matches`` is empty; revisits are found from positions and timestamps.
    """

    env: str
    style: EvalStyle
    thresholds: Thresholds
    runs: list[EvalRun]
    matches: dict[tuple[int, int], Neighbours]

    def num_queries(self) -> int:
        if self.style == "multi_session":
            return sum(int((m.counts() > 0).sum()) for m in self.matches.values())
        return sum(len(r) for r in self.runs)
