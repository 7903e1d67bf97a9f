"""A benchmark's own evaluation, from the descriptors ``clpr eval`` (a trained model) or ``clpr
baseline`` (a training-free descriptor) made for clpr's (this module reads HeLiPR's overlap
files; the metrics are ``clpr.eval.benchmarks``).

An environment's index entry names its benchmark (``clpr prepare wildplaces`` / ``helipr``):
Wild-Places gives inter-sequence Recall@1, @1 % and MRR over the environment's sequences and
intra-sequence Recall@1 and max F1 per test sequence; HeLiPR gives, for every pair of its
evaluated sensors of one location, the cross-sensor Recall@1 and @5 (database: one sensor's
first sequence; queries: every sequence of the other), and HeLiPR's two published settings
where their sensors are there: Ouster - Narrow (database Ouster, queries Aeva and Avia) and
Aeva - Wide (database Aeva, queries Ouster and Velodyne).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clpr.data.overlap import OverlapTruth, load_overlap
from clpr.data.records import EvalSet, Neighbours
from clpr.errors import ClprError
from clpr.eval import benchmarks

HELIPR_SETTINGS = {
    "Ouster - Narrow": ("Ouster", ("Aeva", "Avia")),
    "Aeva - Wide": ("Aeva", ("Ouster", "Velodyne")),
}


@dataclass(frozen=True)
class BenchmarkResult:
    benchmark: str  # wildplaces | helipr
    evaluation: str  # e.g. "venman inter-sequence", "V-03 intra-sequence", "Aeva -> Ouster"
    metrics: dict  # name -> value (percent) or count

    def to_json(self) -> dict:
        return {"benchmark": self.benchmark, "evaluation": self.evaluation, **self.metrics}


@dataclass(frozen=True)
class Described:
    """One evaluated environment: its index entry, set, scan root and per-run descriptors."""

    env: str
    entry: dict
    eval_set: EvalSet
    root: Path
    embeddings: list


def wildplaces_results(d: Described) -> list[BenchmarkResult]:
    spec = d.entry["benchmark"]
    rows = [
        BenchmarkResult(
            "wildplaces",
            f"{d.env} inter-sequence",
            benchmarks.inter_sequence(d.embeddings, d.eval_set.matches),
        )
    ]
    names = [r.name for r in d.eval_set.runs]
    for run in spec.get("intra_runs", []):
        if run not in names:
            raise ClprError(f"environment '{d.env}': no test run '{run}' for intra-sequence")
        k = names.index(run)
        r = d.eval_set.runs[k]
        try:
            metrics = benchmarks.intra_sequence(
                d.embeddings[k],
                r.positions,
                r.timestamps / 1e6,
                spec["intra_world_m"],
                spec["intra_time_s"],
            )
        except ValueError as exc:
            raise ClprError(f"environment '{d.env}', sequence {run}: {exc}") from None
        rows.append(BenchmarkResult("wildplaces", f"{run} intra-sequence", metrics))
    return rows


def _truth_of(d: Described) -> OverlapTruth:
    path = d.root / d.entry["benchmark"]["overlap"]
    truth = load_overlap(path)
    runs = d.eval_set.runs
    same = [r.name for r in runs] == truth.runs and all(
        np.array_equal(r.timestamps, t) for r, t in zip(runs, truth.timestamps)
    )
    if not same:
        raise ClprError(
            f"{path}: its scans are not environment '{d.env}'s test scans; "
            "re-run clpr prepare helipr"
        )
    return truth


def _pair_truth(query: OverlapTruth, run: int, database_index: np.ndarray) -> Neighbours:
    """For each query scan of ``run``, the database scans (by position in the database run)
    it overlaps by more than 0.5."""
    where = {int(m): k for k, m in enumerate(database_index)}
    rows = query.run_positives(run)
    return Neighbours.from_lists(
        [[where[int(m)] for m in rows[i] if int(m) in where] for i in range(len(rows))]
    )


def helipr_results(described: list[Described]) -> list[BenchmarkResult]:
    envs = [d for d in described if d.entry.get("benchmark", {}).get("name") == "helipr"]
    truths = {d.env: _truth_of(d) for d in envs}
    sensor = {d.env: d.entry["benchmark"]["sensor"] for d in envs}
    pairs: dict[tuple[str, str], dict] = {}
    for db in envs:
        for query in envs:
            if db is query or truths[db.env].location != truths[query.env].location:
                continue
            db_index = truths[db.env].matrix_index[0]  # the first (sequence 01) test run
            found = [
                benchmarks.cross_sensor(
                    db.embeddings[0],
                    query.embeddings[r],
                    _pair_truth(truths[query.env], r, db_index),
                )
                for r in range(len(query.embeddings))
            ]
            found = [f for f in found if f is not None]
            if found:
                pairs[(sensor[db.env], sensor[query.env])] = {
                    "recall_at_1": float(np.mean([f["recall_at_1"] for f in found])),
                    "recall_at_5": float(np.mean([f["recall_at_5"] for f in found])),
                    "queries": sum(f["queries"] for f in found),
                }
    rows = [BenchmarkResult("helipr", f"{a} -> {b}", m) for (a, b), m in pairs.items()]
    for name, (db, queries) in HELIPR_SETTINGS.items():
        got = [pairs[(db, q)] for q in queries if (db, q) in pairs]
        if len(got) == len(queries):
            rows.append(
                BenchmarkResult(
                    "helipr",
                    name,
                    {
                        "recall_at_1": float(np.mean([g["recall_at_1"] for g in got])),
                        "recall_at_5": float(np.mean([g["recall_at_5"] for g in got])),
                        "queries": sum(g["queries"] for g in got),
                    },
                )
            )
    return rows


def benchmark_results(described: list[Described]) -> list[BenchmarkResult]:
    rows = []
    for d in described:
        if d.entry.get("benchmark", {}).get("name") == "wildplaces":
            rows += wildplaces_results(d)
    return rows + helipr_results(described)
