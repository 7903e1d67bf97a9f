"""Where retrieval is right and wrong: the top-1 outcome of every query, as pure functions of the
descriptors an evaluation already computed (the retrieval maps of ``clpr report``).

Outcome codes: ``CORRECT`` (the top-1 is a true match), ``WRONG``, ``NO_MATCH`` (the database
holds no true match for this query: it is not counted by Recall@1). For every query the top-1
database index and, where one exists, the geographically nearest true match.

* multi-session: every scan of query run q against database run d (q != d), truth from the
  evaluation set's match lists (as ``retrieval.pair_recall``);
* single-session: every scan with older candidates (at least the time window), a revisit when a
  candidate lies within the radius (as ``retrieval.revisit_recall``).
Both agree with Recall@1 by construction (tested): correct / (correct + wrong) of a pair or a
sequence is its Recall@1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clpr.data.records import EvalSet
from clpr.eval.retrieval import RevisitSearch, pair_search, revisit_search

CORRECT, WRONG, NO_MATCH = 0, 1, 2


@dataclass(frozen=True)
class Outcomes:
    """One row per (query, database run) evaluation: run and scan indices into the set's runs."""

    query_run: np.ndarray  # (M,) int
    query: np.ndarray  # (M,) scan index in its run
    db_run: np.ndarray  # (M,)
    match: np.ndarray  # (M,) top-1 scan index in the database run
    truth: np.ndarray  # (M,) nearest true match in the database run, -1 when none
    outcome: np.ndarray  # (M,) uint8 CORRECT / WRONG / NO_MATCH
    descriptor_distance: np.ndarray  # (M,) to the top-1
    truth_distance: np.ndarray  # (M,) descriptor distance to the true match (NaN when none)

    def __len__(self) -> int:
        return len(self.outcome)

    def recall_at_1(self) -> float:
        counted = self.outcome != NO_MATCH
        return (
            float(100.0 * (self.outcome[counted] == CORRECT).mean())
            if counted.any()
            else float("nan")
        )

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    @staticmethod
    def concat(parts: list["Outcomes"]) -> "Outcomes":
        names = list(Outcomes.__dataclass_fields__)
        if not parts:
            empty = {n: np.zeros(0, np.uint8 if n == "outcome" else np.int64) for n in names}
            empty["descriptor_distance"] = np.zeros(0, np.float32)
            empty["truth_distance"] = np.zeros(0, np.float32)
            return Outcomes(**empty)
        return Outcomes(**{n: np.concatenate([getattr(p, n) for p in parts]) for n in names})


def _nearest(query_xy: np.ndarray, db_xy: np.ndarray, candidates: np.ndarray) -> int:
    if len(candidates) == 0:
        return -1
    d = np.linalg.norm(db_xy[candidates] - query_xy, axis=1)
    return int(candidates[np.argmin(d)])


def multi_session_outcomes(
    eval_set: EvalSet, embeddings: list[np.ndarray], searches: dict | None = None
) -> Outcomes:
    """``searches[(q, d)]``: the pairs' ``retrieval.pair_search`` (made here when not given)."""
    parts = []
    for (q, d), truth in sorted(eval_set.matches.items()):
        if q == d:
            continue
        queries = np.arange(len(eval_set.runs[q]))
        search = searches[(q, d)] if searches is not None else None
        dist, idx = search if search is not None else pair_search(embeddings[d], embeddings[q])
        match = idx[:, 0].astype(np.int64)
        outcome = np.full(len(queries), NO_MATCH, np.uint8)
        nearest = np.full(len(queries), -1, np.int64)
        truth_distance = np.full(len(queries), np.nan, np.float32)
        q_xy, d_xy = eval_set.runs[q].positions, eval_set.runs[d].positions
        for i in queries:
            true = truth[i]
            if len(true):
                outcome[i] = CORRECT if match[i] in true else WRONG
                nearest[i] = _nearest(q_xy[i], d_xy, np.asarray(true))
                diff = np.asarray(embeddings[d][nearest[i]], np.float64) - embeddings[q][i]
                truth_distance[i] = np.linalg.norm(diff)
        parts.append(
            Outcomes(
                np.full(len(queries), q), queries, np.full(len(queries), d), match, nearest,
                outcome, dist[:, 0].astype(np.float32), truth_distance,
            )
        )  # fmt: skip
    return Outcomes.concat(parts)


def search_outcomes(search: RevisitSearch, run: int = 0) -> Outcomes:
    """The outcomes of one sequence's ``retrieval.revisit_search``."""
    revisit = search.revisit
    outcome = np.where(revisit, np.where(search.correct, CORRECT, WRONG), NO_MATCH)
    m = len(search.query)
    return Outcomes(
        np.full(m, run, np.int64),
        search.query.astype(np.int64),
        np.full(m, run, np.int64),
        search.match.astype(np.int64),
        np.where(revisit, search.nearest, -1).astype(np.int64),
        outcome.astype(np.uint8),
        search.distance.astype(np.float32),
        np.where(revisit, search.nearest_distance, np.nan).astype(np.float32),
    )


def revisit_outcomes(
    embedding: np.ndarray,
    positions: np.ndarray,
    timestamps_s: np.ndarray,
    radius_m: float,
    time_window_s: float,
    run: int = 0,
    *,
    inclusive: bool = False,
) -> Outcomes:
    """Chronological queries of one sequence; the database of each is that of
    ``retrieval.database_sizes`` (indices in the sequence's own order)."""
    search = revisit_search(embedding, positions, timestamps_s, radius_m, time_window_s,
                            inclusive=inclusive)  # fmt: skip
    return search_outcomes(search, run)


def environment_outcomes(
    eval_set: EvalSet, embeddings: list[np.ndarray], searches=None
) -> Outcomes:
    """Every query outcome of an evaluation set from its per-run descriptors; ``searches``: the
    set's searches (``clpr.eval.runner.search_environment``), made here when not given."""
    if eval_set.style == "multi_session":
        return multi_session_outcomes(eval_set, embeddings, searches)
    if searches is None:
        th = eval_set.thresholds
        searches = [
            revisit_search(e, run.positions, run.timestamps / 1e6, th.test_m,
                           th.time_window_s or 0.0, inclusive=th.test_inclusive)
            for e, run in zip(embeddings, eval_set.runs)
        ]  # fmt: skip
    return Outcomes.concat([search_outcomes(s, k) for k, s in enumerate(searches)])
