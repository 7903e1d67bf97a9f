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
from clpr.eval.retrieval import database_sizes, knn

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


def multi_session_outcomes(eval_set: EvalSet, embeddings: list[np.ndarray]) -> Outcomes:
    parts = []
    for (q, d), truth in sorted(eval_set.matches.items()):
        if q == d:
            continue
        queries = np.arange(len(eval_set.runs[q]))
        dist, idx = knn(embeddings[d], embeddings[q], 1)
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
    order = np.argsort(timestamps_s, kind="stable")
    emb = np.asarray(embedding, np.float64)
    pos, t = np.asarray(positions, np.float64), np.asarray(timestamps_s, np.float64)
    sorted_t = t[order]
    rows = {k: [] for k in ("query", "match", "truth", "outcome", "distance", "truth_distance")}
    sizes = database_sizes(sorted_t, time_window_s)
    within = np.less_equal if inclusive else np.less
    for rank, q in enumerate(order):
        n = int(sizes[rank])
        if n == 0:
            continue
        candidates = order[:n]
        feat = np.linalg.norm(emb[candidates] - emb[q], axis=1)
        top = int(candidates[np.argmin(feat)])
        geo = np.linalg.norm(pos[candidates] - pos[q], axis=1)
        revisit = within(geo, radius_m)
        if not revisit.any():
            outcome = NO_MATCH
        else:
            outcome = CORRECT if within(np.linalg.norm(pos[top] - pos[q]), radius_m) else WRONG
        rows["query"].append(int(q))
        rows["match"].append(top)
        nearest = int(np.argmin(geo))
        rows["truth"].append(int(candidates[nearest]) if revisit.any() else -1)
        rows["outcome"].append(outcome)
        rows["distance"].append(float(feat.min()))
        rows["truth_distance"].append(float(feat[nearest]) if revisit.any() else np.nan)
    m = len(rows["query"])
    return Outcomes(
        np.full(m, run, np.int64),
        np.asarray(rows["query"], np.int64),
        np.full(m, run, np.int64),
        np.asarray(rows["match"], np.int64),
        np.asarray(rows["truth"], np.int64),
        np.asarray(rows["outcome"], np.uint8),
        np.asarray(rows["distance"], np.float32),
        np.asarray(rows["truth_distance"], np.float32),
    )


def environment_outcomes(eval_set: EvalSet, embeddings: list[np.ndarray]) -> Outcomes:
    """Every query outcome of an evaluation set from its per-run descriptors."""
    if eval_set.style == "multi_session":
        return multi_session_outcomes(eval_set, embeddings)
    th = eval_set.thresholds
    return Outcomes.concat(
        [
            revisit_outcomes(
                e,
                run.positions,
                run.timestamps / 1e6,
                th.test_m,
                th.time_window_s or 0.0,
                k,
                inclusive=th.test_inclusive,
            )
            for k, (e, run) in enumerate(zip(embeddings, eval_set.runs))
        ]
    )
