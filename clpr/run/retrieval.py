"""Retrieval records: every query's top-1 outcome of one evaluation set after a step
(``retrieval/step_N/<set>.npz`` in a run folder; what the retrieval maps draw)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clpr.errors import ClprError
from clpr.eval.outcomes import Outcomes
from clpr.io.atomic import atomic_write
from clpr.io.versioned_npz import read_versioned_npz

RETRIEVAL_FORMAT = "clpr.retrieval"
RETRIEVAL_VERSION = 1


def retrieval_meta(env: str, eval_set, root: Path, recall: float, step: int) -> dict:
    """What a retrieval record says about itself (the file's meta, ``clpr eval``'s records)."""
    return {
        "format": RETRIEVAL_FORMAT,
        "version": RETRIEVAL_VERSION,
        "env": env,
        "set": eval_set.env,
        "style": eval_set.style,
        "step": step,
        "root": str(root),
        "test_m": eval_set.thresholds.test_m,
        "recall_at_1": recall,
        "runs": [r.name for r in eval_set.runs],
    }


def write_record(path: Path, record: "RetrievalRecord") -> Path:
    """Every query's top-1 outcome of one evaluation set, with the runs' positions and scan
    paths — what the retrieval maps draw (a few hundred KB for the benchmark, ints and floats
    only)."""
    arrays = {"meta": np.array(json.dumps(record.meta)), **record.outcomes.arrays()}
    for k, (positions, rel_paths) in enumerate(zip(record.positions, record.rel_paths)):
        arrays[f"positions_{k}"] = np.asarray(positions, np.float64)
        arrays[f"rel_paths_{k}"] = np.array(rel_paths)
    with atomic_write(path, "wb") as handle:
        np.savez_compressed(handle, **arrays)
    return path


@dataclass
class RetrievalRecord:
    meta: dict
    outcomes: Outcomes
    positions: list[np.ndarray]
    rel_paths: list[list[str]]

    def xy(self, runs: np.ndarray, scans: np.ndarray) -> np.ndarray:
        out = np.full((len(runs), 2), np.nan)
        for r in np.unique(runs):
            rows = (runs == r) & (scans >= 0)
            out[rows] = self.positions[r][scans[rows]]
        return out

    def geo_error(self) -> np.ndarray:
        o = self.outcomes
        return np.linalg.norm(self.xy(o.query_run, o.query) - self.xy(o.db_run, o.match), axis=1)


def load_record(path: Path) -> RetrievalRecord:
    meta, arrays = read_versioned_npz(path, "retrieval record")
    if meta.get("format") != RETRIEVAL_FORMAT or meta.get("version") != RETRIEVAL_VERSION:
        raise ClprError(f"{path}: not a clpr retrieval record of version {RETRIEVAL_VERSION}")
    fields = Outcomes.__dataclass_fields__
    outcomes = Outcomes(**{k: arrays[k] for k in fields})
    runs = len(meta["runs"])
    positions = [arrays[f"positions_{k}"] for k in range(runs)]
    paths = [[str(p) for p in arrays[f"rel_paths_{k}"]] for k in range(runs)]
    return RetrievalRecord(meta, outcomes, positions, paths)


def record_from(eval_set, outcomes: Outcomes, root: Path, recall: float, step) -> RetrievalRecord:
    """A record of one evaluation set's outcomes after (1-based) ``step``."""
    meta = retrieval_meta(eval_set.env, eval_set, root, recall, step)
    positions = [np.asarray(r.positions, np.float64) for r in eval_set.runs]
    return RetrievalRecord(meta, outcomes, positions, [list(r.rel_paths) for r in eval_set.runs])
