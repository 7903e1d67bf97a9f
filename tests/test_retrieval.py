"""Retrieval metrics on toy inputs whose answers are worked out by hand."""

import numpy as np
import pytest

from clpr.data.records import Neighbours
from clpr.eval.retrieval import multi_session_recall, pair_recall, revisit_recall


def test_pair_recall_by_hand():
    # 1-D descriptors. Database 0..9 at x = 0, 10, ..., 90.
    database = np.arange(10, dtype=np.float32)[:, None] * 10
    queries = np.array([[1.0], [19.0], [52.0], [70.0]], np.float32)
    # q0 nearest 0 (true) -> rank 1; q1 order 20,10,30 -> truth {10}: rank 2;
    # q2 order 50,60,40,70 -> truth {70}: rank 4; q3 has no true match: not evaluated.
    truth = Neighbours.from_lists([[0], [1], [7], []])
    r = pair_recall(database, queries, truth, num_neighbours=5)
    assert r.num_queries == 3
    np.testing.assert_allclose(r.recall_at_k, [100 / 3, 200 / 3, 200 / 3, 100, 100])
    # |db| = 10 -> top max(round(0.1), 1) = 1 counts for Recall@1%.
    assert r.recall_at_1pct == pytest.approx(100 / 3)


def test_recall_at_one_percent_uses_rounded_share_of_database():
    database = np.arange(250, dtype=np.float32)[:, None]
    queries = np.array([[0.2]], np.float32)  # neighbours by distance: 0, 1, 2, 3 ...
    r = pair_recall(database, queries, Neighbours.from_lists([[2]]), num_neighbours=25)
    # round(250 / 100) = 2 (banker's rounding of 2.5) -> top-2 = {0, 1}: a miss at 1 %
    assert r.recall_at_k[2] == 100 and r.recall_at_1pct == 0.0
    r = pair_recall(database, queries, Neighbours.from_lists([[1]]), num_neighbours=25)
    assert r.recall_at_1pct == 100.0


def test_no_evaluable_query_returns_none():
    db = np.zeros((3, 2), np.float32)
    assert pair_recall(db, db, Neighbours.from_lists([[], [], []])) is None


def test_multi_session_is_unweighted_mean_over_pairs():
    # Run 0 has 1 query that hits; run 1 has 2 queries, one hit, one miss.
    e0 = np.array([[0.0], [10.0]], np.float32)
    e1 = np.array([[0.1], [9.9]], np.float32)
    matches = {
        (0, 1): Neighbours.from_lists([[0], []]),  # query 0 of run 0 -> db run 1 idx 0
        (1, 0): Neighbours.from_lists([[0], [0]]),
    }  # q1 of run1 retrieves 1: a miss
    r = multi_session_recall([e0, e1], matches, num_neighbours=2)
    # pair (0,1): 100 %; pair (1,0): 50 %; mean 75 % (pooled would be 66.7 %)
    assert r.recall_at_1 == pytest.approx(75.0) and r.num_pairs == 2 and r.num_queries == 3


def test_revisit_recall_time_window_and_true_revisits():
    t = np.array([0.0, 10.0, 100.0, 105.0, 200.0])
    pos = np.array([[0, 0], [50, 0], [1, 0], [300, 0], [49, 0]], float)
    emb = np.array([[0.0], [5.0], [0.1], [9.0], [0.2]])
    # q2 (t=100): candidates t<=10 -> {0,1}; revisit of 0 (1 m); top-1 = 0 -> correct.
    # q3 (t=105): candidates {0,1}; nothing within 10 m -> not a revisit.
    # q4 (t=200): candidates {0,1,2,3}; revisit of 1 (1 m) ; top-1 by descriptor = 2 -> wrong.
    r = revisit_recall(emb, pos, t, radius_m=10.0, time_window_s=90.0)
    assert (r.num_revisits, r.num_correct) == (2, 1) and r.recall_at_1 == pytest.approx(50.0)


def test_revisit_recall_is_order_independent_and_chunk_independent():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 600, 300))
    pos = np.cumsum(rng.normal(0, 3, (300, 2)), axis=0)
    emb = pos + rng.normal(0, 2, pos.shape)
    base = revisit_recall(emb, pos, t, 10.0, 90.0)
    perm = rng.permutation(300)
    assert revisit_recall(emb[perm], pos[perm], t[perm], 10.0, 90.0) == base
    assert revisit_recall(emb, pos, t, 10.0, 90.0, chunk=7) == base


def test_single_session_database_includes_the_first_scan_inside_the_window():
    """InCloud / LoGG3D-Net: tt = first index with t > t_q - w, database [:tt + 1]."""
    from clpr.eval.retrieval import database_sizes, revisit_recall

    t = np.array([0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0])
    # q at 30 s, window 30 s: scans <= 0 s are older (1), plus the first newer one (10 s)
    assert database_sizes(t, 30.0).tolist() == [0, 0, 0, 2, 3, 4, 5]
    assert database_sizes(np.array([0.0, 29.9, 31.0]), 30.0).tolist() == [0, 0, 2]
    # the boundary scan decides: the query at 60 s revisits only the scan at 40 s (in [:tt + 1])
    pos = np.array([[0, 0], [100, 0], [200, 0], [300, 0], [400, 0], [500, 0], [400, 1.0]])
    emb = pos.astype(np.float32)
    r = revisit_recall(emb, pos, t, 3.0, 30.0)
    assert r.num_revisits == 1 and r.recall_at_1 == 100.0


def test_revisit_flags_count_what_revisit_recall_counts():
    from clpr.eval.retrieval import revisit_flags, revisit_recall

    rng = np.random.default_rng(4)
    t = np.sort(rng.uniform(0, 600, 300))
    pos = np.cumsum(rng.normal(0, 2, (300, 2)), axis=0)
    for inclusive in (False, True):
        flags = revisit_flags(pos, t, 3.0, 30.0, inclusive)
        r = revisit_recall(pos.astype(np.float32), pos, t, 3.0, 30.0, inclusive=inclusive)
        assert flags.sum() == r.num_revisits > 0
