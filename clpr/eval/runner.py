"""Runs a descriptor function over an environment's evaluation set (this module reads scans)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from clpr.data import pointnetvlad as pnv
from clpr.data.records import EvalSet
from clpr.eval.outcomes import Outcomes, environment_outcomes
from clpr.eval.retrieval import multi_session_recall, pair_search, revisit_search
from clpr.models.describe import Describe, describe_in_batches


@dataclass(frozen=True)
class EnvironmentResult:
    env: str
    style: str
    recall_at_1: float  # percent
    recall_at_1pct: float  # percent (NaN for single-session)
    num_queries: int
    database_size: float  # mean database size per evaluation (places)

    def to_json(self) -> dict:
        return asdict(self)


class CloudFiles:
    """A run's model-input clouds, read from their files a slice at a time."""

    def __init__(self, root: Path, rel_paths: list[str]) -> None:
        self.root, self.rel_paths = root, list(rel_paths)

    def __len__(self) -> int:
        return len(self.rel_paths)

    def __getitem__(self, rows: slice) -> np.ndarray:
        return pnv.read_clouds(self.root, self.rel_paths[rows])


def describe_runs(eval_set: EvalSet, root: Path, describe: Describe, batch: int = 64) -> list:
    """(N_r, D) float32 descriptors per run of the set."""
    runs = eval_set.runs
    return [describe_in_batches(describe, CloudFiles(root, r.rel_paths), batch) for r in runs]


def evaluate_environment(
    eval_set: EvalSet, root: Path, describe: Describe, batch: int = 64
) -> EnvironmentResult:
    embeddings = describe_runs(eval_set, root, describe, batch)
    return score_environment(eval_set, embeddings)


def evaluate_with_outcomes(
    eval_set: EvalSet, root: Path, describe: Describe, batch: int = 64
) -> tuple[EnvironmentResult, Outcomes]:
    """The metrics and every query's top-1 outcome, from one pass of describing and one search
    per run pair (or sequence)."""
    return score_with_outcomes(eval_set, describe_runs(eval_set, root, describe, batch))


def score_with_outcomes(
    eval_set: EvalSet, embeddings: list[np.ndarray]
) -> tuple[EnvironmentResult, Outcomes]:
    """The metrics and every query's outcome of precomputed descriptors (pure)."""
    searches = search_environment(eval_set, embeddings)
    return (
        score_environment(eval_set, embeddings, searches),
        environment_outcomes(eval_set, embeddings, searches),
    )


def search_environment(eval_set: EvalSet, embeddings: list[np.ndarray]):
    """The kNN searches that both the metrics and the outcomes are read from: multi-session,
    ``{(q, d): pair_search}`` of every pair of distinct runs with match lists; single-session,
    one ``revisit_search`` per sequence (pure)."""
    if eval_set.style == "multi_session":
        return {
            (q, d): pair_search(embeddings[d], embeddings[q])
            for (q, d) in sorted(eval_set.matches)
            if q != d
        }
    th = eval_set.thresholds
    return [
        revisit_search(e, run.positions, run.timestamps / 1e6, th.test_m,
                       th.time_window_s or 0.0, inclusive=th.test_inclusive)
        for e, run in zip(embeddings, eval_set.runs)
    ]  # fmt: skip


def score_environment(
    eval_set: EvalSet, embeddings: list[np.ndarray], searches=None
) -> EnvironmentResult:
    """Metrics of precomputed per-run descriptors (pure); ``searches``: the set's
    ``search_environment``, made here when not given."""
    searches = search_environment(eval_set, embeddings) if searches is None else searches
    if eval_set.style == "multi_session":
        r = multi_session_recall(embeddings, eval_set.matches, searches=searches)
        db = float(np.mean([len(run) for run in eval_set.runs]))
        return EnvironmentResult(
            eval_set.env, eval_set.style, r.recall_at_1, r.recall_at_1pct, r.num_queries, db
        )
    results = [s.summary() for s in searches]
    results = [r for r in results if r.num_revisits > 0]
    if not results:
        raise ValueError(f"environment '{eval_set.env}': no query has a true revisit")
    # MulRan convention: environment value = mean over its sequences (InCloud: 02 and 03).
    recall = float(np.mean([r.recall_at_1 for r in results]))
    db = float(np.mean([len(run) for run in eval_set.runs]) / 2)
    return EnvironmentResult(
        eval_set.env, eval_set.style, recall, float("nan"), sum(r.num_revisits for r in results), db
    )
