"""Wild-Places' and HeLiPR's own metrics, as pure functions of descriptors and ground truth,
computed beside clpr's (``clpr eval`` on an environment whose index entry names its benchmark).

* **Wild-Places inter-sequence** (``eval/inter-sequence.py``): per ordered pair of sequences
  (database, query), Recall@1, Recall@1 % and MRR over the queries with a true match, then the
  mean over pairs. MRR is Wild-Places': the mean of 1/rank over the queries whose first true
  match is among the top 25 (a query with none adds nothing rather than 0).
* **Wild-Places intra-sequence** (``eval/intra-sequence.py``, thresholds of
  ``eval/scancontext/sc_eval_config.yaml``): chronological queries at least 600 s after the
  sequence's start, each against the scans at least 600 s older (and the first newer one, the
  script's ``[:tt + 1]``); a revisit has one within 3 m. Recall@1 = correct top-1 / revisits;
  max F1 over 1000 thresholds in [0, 1] on the top-1's cosine distance (descriptors normalised,
  as the script's ``1 - q.d`` presumes): a top-1 closer than the threshold is a true positive
  when within 3 m, else a false positive; a farther one is a false negative when the query is a
  revisit.
* **HeLiPR cross-sensor** (LoGG3D-Net's ``eval_inter_sequence.py`` in HeLiPR-Place-Recognition):
  database one sensor's sequence, queries another's; a true match overlaps by more than 0.5;
  Recall@1 and @5 over the queries with one.
All values are percentages.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clpr.data.records import Neighbours
from clpr.eval.retrieval import database_sizes, knn

MRR_DEPTH = 25
F1_THRESHOLDS = np.linspace(0.0, 1.0, 1000)


@dataclass(frozen=True)
class PairRanks:
    recall_at_1: float
    recall_at_1pct: float
    mrr: float
    num_queries: int


def pair_ranks(database: np.ndarray, queries: np.ndarray, truth: Neighbours) -> PairRanks | None:
    """One (database, query) pair's Recall@1, @1 % and Wild-Places' MRR; None without a query
    that has a true match."""
    evaluated = np.flatnonzero(truth.counts() > 0)
    if len(evaluated) == 0:
        return None
    one_percent = max(int(round(len(database) / 100.0)), 1)
    depth = min(max(MRR_DEPTH, one_percent), len(database))
    _, idx = knn(database, queries[evaluated], depth)
    first, hit_1pct = [], []
    for row, q in enumerate(evaluated):
        correct = np.isin(idx[row], truth[q])
        ranks = np.flatnonzero(correct[:MRR_DEPTH])
        first.append(int(ranks[0]) + 1 if len(ranks) else 0)
        hit_1pct.append(bool(correct[:one_percent].any()))
    first = np.array(first)
    found = first[first > 0]
    mrr = float(np.mean(1.0 / found) * 100.0) if len(found) else 0.0
    return PairRanks(
        float(np.mean(first == 1) * 100.0), float(np.mean(hit_1pct) * 100.0), mrr, len(evaluated)
    )


def inter_sequence(embeddings: list[np.ndarray], matches: dict) -> dict:
    """Wild-Places' inter-sequence means over every ordered pair with a query."""
    pairs = [
        pair_ranks(embeddings[d], embeddings[q], truth)
        for (q, d), truth in sorted(matches.items())
        if q != d
    ]
    pairs = [p for p in pairs if p is not None]
    if not pairs:
        raise ValueError("no (database, query) pair has a query with a true match")
    return {
        "recall_at_1": float(np.mean([p.recall_at_1 for p in pairs])),
        "recall_at_1pct": float(np.mean([p.recall_at_1pct for p in pairs])),
        "mrr": float(np.mean([p.mrr for p in pairs])),
        "pairs": len(pairs),
    }


def _unit(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float64)
    return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)


def intra_sequence(
    embeddings: np.ndarray,
    positions: np.ndarray,
    timestamps_s: np.ndarray,
    world_m: float = 3.0,
    time_s: float = 600.0,
) -> dict:
    """Wild-Places' intra-sequence Recall@1 and max F1 of one sequence."""
    order = np.argsort(timestamps_s, kind="stable")
    emb, pos = _unit(embeddings)[order], np.asarray(positions, np.float64)[order]
    sizes = database_sizes(np.asarray(timestamps_s, np.float64)[order], time_s)
    top_distance, correct, revisit = [], [], []
    for q in np.flatnonzero(sizes):
        seen = slice(0, int(sizes[q]))
        cosine = 1.0 - emb[seen] @ emb[q]
        world = np.linalg.norm(pos[seen] - pos[q], axis=1)
        top = int(np.argmin(cosine))
        top_distance.append(cosine[top])
        correct.append(world[top] < world_m)
        revisit.append(bool((world < world_m).any()))
    d, ok, rev = np.array(top_distance), np.array(correct, bool), np.array(revisit, bool)
    if not rev.any():
        raise ValueError("no query has a true revisit")
    positive = d[:, None] < F1_THRESHOLDS[None, :]
    tp = (positive & ok[:, None]).sum(axis=0)
    fp = (positive & ~ok[:, None]).sum(axis=0)
    fn = (~positive & rev[:, None]).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        precision, recall = tp / (tp + fp), tp / (tp + fn)
        f1 = np.where(tp > 0, 2 * precision * recall / (precision + recall), 0.0)
    return {
        "recall_at_1": float(ok.sum() / rev.sum() * 100.0),
        "max_f1": float(f1.max() * 100.0),
        "revisits": int(rev.sum()),
        "queries": len(d),
    }


def cross_sensor(database: np.ndarray, queries: np.ndarray, truth: Neighbours) -> dict | None:
    """HeLiPR's Recall@1 and @5 of one (database, query) sequence pair; None without a query
    that has a true match."""
    evaluated = np.flatnonzero(truth.counts() > 0)
    if len(evaluated) == 0:
        return None
    _, idx = knn(database, queries[evaluated], 5)
    hits = np.array([np.isin(idx[r], truth[q]) for r, q in enumerate(evaluated)])
    return {
        "recall_at_1": float(hits[:, 0].mean() * 100.0),
        "recall_at_5": float(hits[:, :5].any(axis=1).mean() * 100.0),
        "queries": len(evaluated),
    }
