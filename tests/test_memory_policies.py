"""Memory policies on hand-made sets where the right choice is known."""

import numpy as np
import pytest

from clpr.data.layout import OXFORD_THRESHOLDS
from clpr.data.pointnetvlad import RunScans
from clpr.data.tuples import build_training_set
from clpr.errors import ClprError
from clpr.training.memory_policies import Candidates, build_policy
from clpr.training.memory_policies.loss_aware import pair_losses, region_quotas


def _places(positions):
    """A training set from (N, 2) positions (positives within 10 m, negatives beyond 50 m)."""
    n = len(positions)
    run = RunScans(
        "r", [f"e/{i}.bin" for i in range(n)], np.arange(n), np.asarray(positions, float)
    )
    return build_training_set("e", [run], OXFORD_THRESHOLDS)


def _pairs_at(n_places, spacing=100.0):
    """Two scans 3 m apart at each of ``n_places`` places ``spacing`` apart: one positive each."""
    return [[spacing * (i // 2) + 3.0 * (i % 2), 0.0] for i in range(2 * n_places)]


def _check_valid(ts, pairs):
    clouds = [c for p in pairs for c in (p.anchor, p.positive)]
    assert len(clouds) == len(set(clouds))  # no cloud twice
    assert all(p.positive in ts.positives[p.anchor] for p in pairs)


def test_unknown_policy_and_parameter_are_named():
    with pytest.raises(
        ClprError, match="unknown memory policy 'best'; valid: coverage, loss_aware"
    ):
        build_policy("best", {})
    with pytest.raises(ClprError, match="memory policy 'loss_aware': unknown parameter.*floorr"):
        build_policy("loss_aware", {"floorr": 1})


def test_difficulty_is_the_pair_triplet_loss_against_the_nearest_negative():
    ts = _places(_pairs_at(3))  # places at 0, 100, 200 m
    emb = np.array([[0.0], [0.1], [0.5], [0.5], [2.0], [2.9]], np.float32)
    losses = pair_losses(ts, emb, margin=0.2)
    # anchor 0: d(a,p) 0.1, nearest negative at 0.5: [0.1 - 0.5 + 0.2]_+ = 0
    assert losses[0] == {1: 0.0}
    # anchor 4: d(4,5) = 0.9, nearest negative (2 or 3) at 1.5: 0
    # anchor 5: d = 0.9, nearest negative at 2.4: 0; anchor 1: d 0.1, negatives at 0.4 -> 0
    # anchor 2: d(2,3) = 0 ...; the hard one: move 3 far away
    emb[3] = [3.0]
    losses = pair_losses(ts, emb, margin=0.2)
    # anchor 2 -> 3: d 2.5, nearest negative 1 at 0.4: 2.5 - 0.4 + 0.2 = 2.3
    assert losses[2][3] == pytest.approx(2.3)
    assert losses[0][1] == 0.0


def test_loss_aware_draws_the_hardest_pair_most_often():
    ts = _places(_pairs_at(10))
    emb = np.zeros((20, 2), np.float32)
    emb[:, 0] = np.arange(20) * 10.0  # places far apart in embedding: every pair easy ...
    emb[1::2, 1] = 0.1
    emb[7, 1] = 30.0  # ... but place 3's positive lies far from its anchor: the hard pair
    policy = build_policy("loss_aware", {})
    counts = np.zeros(20)
    for seed in range(200):
        pairs = policy.select(Candidates("e", ts, emb), 2, None, np.random.default_rng(seed))
        _check_valid(ts, pairs)
        for p in pairs:
            counts[p.anchor] += 1
    place = counts.reshape(10, 2).sum(1)
    assert place.argmax() == 3 and place[3] > 2 * np.delete(place, 3).max()
    assert (place > 0).sum() >= 8  # easy places are still drawn now and then (the floor)


def test_loss_aware_keeps_every_region_its_share():
    # two regions 10 km apart, 10 places each; every hard pair is in the first region
    positions = _pairs_at(10) + [[x + 10_000.0, y] for x, y in _pairs_at(10)]
    ts = _places(positions)
    emb = np.zeros((40, 1), np.float32)
    emb[:, 0] = np.arange(40) * 10.0
    emb[1:20:2, 0] += 9.0  # region 1: positives nearly as far as the next place
    policy = build_policy("loss_aware", {"pairs_per_region": 4})
    for seed in range(5):
        pairs = policy.select(Candidates("e", ts, emb), 8, None, np.random.default_rng(seed))
        _check_valid(ts, pairs)
        in_first = sum(p.anchor < 20 for p in pairs)
        assert in_first == 4, seed


def test_region_quotas_sum_to_the_count():
    labels = np.array([0] * 5 + [1] * 3 + [2] * 2)
    assert region_quotas(labels, 4) == {0: 2, 1: 1, 2: 1}
    assert sum(region_quotas(labels, 7).values()) == 7


def test_coverage_never_takes_a_duplicate_before_distinct_places():
    # six distinct places, and place 0 scanned again and again (8 near-identical scans)
    positions = _pairs_at(6) + [[1.0 + 0.1 * k, 0.0] for k in range(6)]
    ts = _places(positions)
    rng = np.random.default_rng(0)
    emb = rng.normal(size=(6, 16)).astype(np.float32)
    emb = np.repeat(emb, 2, axis=0) + 0.05 * rng.normal(size=(12, 16)).astype(np.float32)
    dup = emb[0] + 0.01 * rng.normal(size=(6, 16)).astype(np.float32)
    emb = np.concatenate([emb, dup]).astype(np.float32)
    policy = build_policy("coverage", {})
    for seed in range(10):
        cand = Candidates("e", ts, emb, augmented=emb + 0.01)
        pairs = policy.select(cand, 6, None, np.random.default_rng(seed))
        _check_valid(ts, pairs)
        places = sorted(min(int(positions[p.anchor][0] // 100), 5) for p in pairs)
        assert places == [0, 1, 2, 3, 4, 5], (seed, places)
    # the random policy piles up the duplicates now and then
    random_policy = build_policy("random", {})
    piled = 0
    for seed in range(50):
        pairs = random_policy.select(Candidates("e", ts, emb), 6, None, np.random.default_rng(seed))
        places = [min(int(positions[p.anchor][0] // 100), 5) for p in pairs]
        piled += len(set(places)) < 6
    assert piled > 10


def test_coverage_prunes_the_most_redundant_stored_pairs():
    rng = np.random.default_rng(1)
    distinct = rng.normal(size=(4, 8))
    emb = np.concatenate([distinct, distinct[:1] + 1e-3, distinct[:1] + 2e-3])  # 2 copies of #0
    emb = np.stack([emb, emb], axis=1).astype(np.float32)  # (6 pairs, anchor/positive, D)
    from clpr.training.memory import MemoryPair

    pairs = [MemoryPair("e", 2 * i, 2 * i + 1) for i in range(6)]
    kept = build_policy("coverage", {}).keep(pairs, 4, emb, None, np.random.default_rng(0))
    anchors = sorted(p.anchor // 2 for p in kept)
    assert len(anchors) == 4 and {1, 2, 3} <= set(anchors)  # one of the three copies stays
