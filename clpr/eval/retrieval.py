"""Place-recognition retrieval metrics as pure functions of descriptors and ground truth.

* Multi-session (PointNetVLAD / MinkLoc3D / InCloud ``eval_multisession``): for every ordered pair
  (database run d, query run q), q != d, exact kNN, Recall@1..@K and Recall@1%, then the
  unweighted mean over pairs.
* Single-session revisits (MulRan / KITTI, InCloud ``eval_singlesession``, LoGG3D-Net
  ``eval_sequence``): chronological queries, database = scans at least ``time_window`` older,
  counted only when a true revisit exists; top-1 correct within the radius.
All values are percentages (InCloud mixes fractions and percents; clpr never does).
"""

from __future__ import annotations

from dataclasses import dataclass

import faiss
import numpy as np

from clpr.data.records import Neighbours


def knn(database: np.ndarray, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact Euclidean kNN (faiss ``IndexFlatL2``): (distances, indices), each (Q, k)."""
    database = np.ascontiguousarray(database, dtype=np.float32)
    queries = np.ascontiguousarray(queries, dtype=np.float32)
    index = faiss.IndexFlatL2(database.shape[1])
    index.add(database)
    sq, idx = index.search(queries, min(k, len(database)))
    return np.sqrt(np.maximum(sq, 0.0)), idx


@dataclass(frozen=True)
class PairRecall:
    recall_at_k: np.ndarray  # (K,) percent, cumulative
    recall_at_1pct: float  # percent
    num_queries: int  # queries with at least one true match


def _one_percent(size: int) -> int:
    return max(int(round(size / 100.0)), 1)


def pair_search(
    database: np.ndarray, queries: np.ndarray, num_neighbours: int = 25
) -> tuple[np.ndarray, np.ndarray]:
    """The one kNN search of a (database run, query run) pair that its recall and its queries'
    outcomes are read from: (distances, indices) of every query, as deep as Recall@K and
    Recall@1% need."""
    k = min(num_neighbours, len(database))
    return knn(database, queries, max(k, _one_percent(len(database))))


def pair_recall(
    database: np.ndarray,
    queries: np.ndarray,
    truth: Neighbours,
    num_neighbours: int = 25,
    search: tuple[np.ndarray, np.ndarray] | None = None,
) -> PairRecall | None:
    """Recall of one (database run, query run) pair; None when no query has a true match.
    ``search``: the pair's ``pair_search`` (made here when not given)."""
    evaluated = np.flatnonzero(truth.counts() > 0)
    if len(evaluated) == 0:
        return None
    k = min(num_neighbours, len(database))
    one_percent = _one_percent(len(database))
    _, idx = pair_search(database, queries, num_neighbours) if search is None else search
    idx = idx[evaluated]
    first_hit = np.full(len(evaluated), -1)
    hit_1pct = np.zeros(len(evaluated), bool)
    for row, q in enumerate(evaluated):
        correct = np.isin(idx[row], truth[q])
        ranks = np.flatnonzero(correct[:k])
        first_hit[row] = ranks[0] if len(ranks) else -1
        hit_1pct[row] = correct[:one_percent].any()
    counts = np.bincount(first_hit[first_hit >= 0], minlength=num_neighbours)[:num_neighbours]
    recall = np.cumsum(counts) / len(evaluated) * 100.0
    return PairRecall(recall, float(hit_1pct.mean() * 100.0), len(evaluated))


@dataclass(frozen=True)
class MultiSessionRecall:
    recall_at_k: np.ndarray  # (K,) percent, mean over pairs
    recall_at_1pct: float
    num_pairs: int
    num_queries: int

    @property
    def recall_at_1(self) -> float:
        return float(self.recall_at_k[0])


def multi_session_recall(
    embeddings: list[np.ndarray],
    matches: dict[tuple[int, int], Neighbours],
    num_neighbours: int = 25,
    searches: dict | None = None,
) -> MultiSessionRecall:
    """``embeddings[r]`` (N_r, D) per run; ``matches[(q, d)]`` true database indices per query;
    ``searches[(q, d)]``: the pairs' ``pair_search`` (made here when not given)."""
    pairs = []
    for (q, d), truth in sorted(matches.items()):
        if q != d:
            search = None if searches is None else searches[(q, d)]
            result = pair_recall(embeddings[d], embeddings[q], truth, num_neighbours, search)
            if result is not None:
                pairs.append(result)
    if not pairs:
        raise ValueError("no (database, query) pair has a query with a true match")
    return MultiSessionRecall(
        np.mean([p.recall_at_k for p in pairs], axis=0),
        float(np.mean([p.recall_at_1pct for p in pairs])),
        len(pairs),
        sum(p.num_queries for p in pairs),
    )


@dataclass(frozen=True)
class RevisitRecall:
    recall_at_1: float  # percent of revisit queries whose top-1 is within the radius
    num_revisits: int
    num_correct: int


def database_sizes(sorted_t: np.ndarray, time_window_s: float) -> np.ndarray:
    """For each query q of a chronological sequence, its database is scans [0, n[q]).

    As InCloud's ``eval_singlesession`` and LoGG3D-Net's evaluation: queries less than the
    window after the first scan have none; the others get every scan at least the window older
    *and* the first one newer than that (``[:tt + 1]``, tt the first index with t > t_q - w),
    never the query itself."""
    older = np.searchsorted(sorted_t, sorted_t - time_window_s, side="right")
    if not len(sorted_t):
        return older
    eligible = sorted_t - sorted_t[0] >= time_window_s
    return np.where(eligible, np.minimum(older + 1, np.arange(len(sorted_t))), 0)


def revisit_flags(
    positions: np.ndarray,
    timestamps_s: np.ndarray,
    radius_m: float,
    time_window_s: float,
    inclusive: bool = False,
) -> np.ndarray:
    """(N,) bool in the sequence's own order: whether scan q is a true revisit (some scan of its
    database, ``database_sizes``, within the radius) — what ``revisit_recall`` counts."""
    order = np.argsort(timestamps_s, kind="stable")
    pos = np.asarray(positions, np.float64)[order]
    sizes = database_sizes(np.asarray(timestamps_s, np.float64)[order], time_window_s)
    within = np.less_equal if inclusive else np.less
    flags = np.zeros(len(pos), bool)
    for rank in np.flatnonzero(sizes):
        geo = np.linalg.norm(pos[: sizes[rank]] - pos[rank], axis=1)
        flags[order[rank]] = bool(within(geo, radius_m).any())
    return flags


@dataclass(frozen=True)
class RevisitSearch:
    """Per query with a database (``database_sizes``), in the sequence's own scan indices: its
    top-1, whether it is a true revisit and whether the top-1 is within the radius, the nearest
    candidate in space (its true match where it is a revisit) and the descriptor distances."""

    query: np.ndarray
    match: np.ndarray
    nearest: np.ndarray
    revisit: np.ndarray  # bool
    correct: np.ndarray  # bool (revisit and top-1 within the radius)
    distance: np.ndarray  # descriptor distance to the top-1
    nearest_distance: np.ndarray  # descriptor distance to the nearest candidate in space

    def summary(self) -> RevisitRecall:
        revisits, correct = int(self.revisit.sum()), int(self.correct.sum())
        recall = 100.0 * correct / revisits if revisits else float("nan")
        return RevisitRecall(recall, revisits, correct)


def revisit_search(
    embeddings: np.ndarray,
    positions: np.ndarray,
    timestamps_s: np.ndarray,
    radius_m: float,
    time_window_s: float,
    chunk: int = 1024,
    *,
    inclusive: bool = False,
) -> RevisitSearch:
    """The one search of a sequence that its revisit recall and its queries' outcomes are read
    from: chronological queries, each against its older scans; ``inclusive``: within means
    <= radius (LoGG3D-Net's KITTI), else < (InCloud's MulRan)."""
    within = np.less_equal if inclusive else np.less
    order = np.argsort(timestamps_s, kind="stable")
    emb = np.asarray(embeddings, np.float64)[order]
    pos, t = np.asarray(positions, np.float64)[order], np.asarray(timestamps_s, np.float64)[order]
    n_candidates = database_sizes(t, time_window_s)  # query q's database: scans [0, n[q])
    parts = []
    sq_norm = (emb**2).sum(axis=1)
    for start in range(0, len(emb), chunk):
        q = np.arange(start, min(start + chunk, len(emb)))
        q = q[n_candidates[q] > 0]
        if len(q) == 0:
            continue
        width = int(n_candidates[q].max())
        valid = np.arange(width)[None, :] < n_candidates[q][:, None]
        geo = np.linalg.norm(pos[q][:, None, :] - pos[None, :width, :], axis=2)
        geo = np.where(valid, geo, np.inf)
        is_revisit = within(geo, radius_m).any(axis=1)
        feat = sq_norm[q][:, None] + sq_norm[None, :width] - 2.0 * emb[q] @ emb[:width].T
        feat = np.where(valid, feat, np.inf)
        rows = np.arange(len(q))
        top1, nearest = np.argmin(feat, axis=1), np.argmin(geo, axis=1)
        correct = is_revisit & within(geo[rows, top1], radius_m)
        parts.append((q, top1, nearest, is_revisit, correct, feat[rows, top1], feat[rows, nearest]))
    if not parts:
        index, flag, value = np.zeros(0, np.int64), np.zeros(0, bool), np.zeros(0)
        return RevisitSearch(index, index, index, flag, flag, value, value)
    q, top1, nearest, revisit, correct, d_top, d_near = (np.concatenate(c) for c in zip(*parts))
    d_top, d_near = np.sqrt(np.maximum(d_top, 0.0)), np.sqrt(np.maximum(d_near, 0.0))
    return RevisitSearch(order[q], order[top1], order[nearest], revisit, correct, d_top, d_near)


def revisit_recall(
    embeddings: np.ndarray,
    positions: np.ndarray,
    timestamps_s: np.ndarray,
    radius_m: float,
    time_window_s: float,
    chunk: int = 1024,
    *,
    inclusive: bool = False,
) -> RevisitRecall:
    """Single-session revisit Recall@1 (MulRan 10 m / 90 s, KITTI 3 m / 30 s): the share of the
    true revisits whose top-1 is within the radius (``revisit_search``)."""
    search = revisit_search(embeddings, positions, timestamps_s, radius_m, time_window_s, chunk,
                            inclusive=inclusive)  # fmt: skip
    return search.summary()
