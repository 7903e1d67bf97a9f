import numpy as np
import pytest
import torch

from clpr.data.layout import OXFORD_THRESHOLDS
from clpr.data.pointnetvlad import RunScans
from clpr.data.tuples import build_training_set
from clpr.losses.triplet import TripletLoss
from clpr.training.batches import PairBatchSampler, make_batch, masks


def _masks():
    pos = torch.tensor([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], dtype=torch.bool)
    neg = ~(pos | torch.eye(4, dtype=torch.bool))
    return pos, neg


def test_batch_hard_triplet_by_hand():
    emb = torch.tensor([[0.0, 0.0], [0.5, 0.0], [0.0, 1.0], [0.0, 0.6]], requires_grad=True)
    pos, neg = _masks()
    loss, stats = TripletLoss(margin=0.2, swap=False)(emb, pos, neg)
    # anchor 0: d(0,1)=0.5, nearest negative d(0,3)=0.6 -> 0.1; anchor 1: 0.5 - d(1,3)=0.781 -> 0
    # anchor 2: d(2,3)=0.4 - d(2,0)=1.0 -> 0; anchor 3: 0.4 - d(3,0)=0.6 -> 0.0 (exactly 0)
    assert loss.item() == pytest.approx(0.1, abs=1e-6)
    assert stats["num_triplets"] == 4 and stats["num_non_zero"] == 1
    loss.backward()
    assert emb.grad.abs().sum() > 0


def test_swap_uses_the_positive_negative_distance():
    emb = torch.tensor([[0.0, 0.0], [0.5, 0.0], [0.0, 1.0], [0.55, 0.3]])
    pos, neg = _masks()
    plain, _ = TripletLoss(swap=False)(emb, pos, neg)
    swapped, _ = TripletLoss(swap=True)(emb, pos, neg)
    # anchor 0: hardest neg 3 at 0.626, but d(1,3)=0.304 -> swap makes the term larger
    assert swapped.item() > plain.item()


def test_batch_all_averages_non_zero_triplets():
    emb = torch.tensor([[0.0, 0.0], [0.5, 0.0], [0.0, 1.0], [0.0, 0.6]])
    pos, neg = _masks()
    loss, stats = TripletLoss(swap=False, mining="all")(emb, pos, neg)
    # triplets (a,p,n): 8 in all; non-zero: (0,1,3): 0.5-0.6+0.2=0.1; (0,1,2): 0.5-1+0.2<0;
    # (1,0,2): 0.5-1.118<0; (1,0,3): 0.5-0.781+0.2<0; (2,3,0):0.4-1+.2<0; (2,3,1):<0;
    # (3,2,0): 0.4-0.6+0.2=0; (3,2,1): 0.4-0.781+0.2<0
    assert stats["num_triplets"] == 8 and stats["num_non_zero"] == 1
    assert loss.item() == pytest.approx(0.1, abs=1e-6)


def test_no_active_triplet_gives_zero_with_gradient_graph():
    emb = torch.tensor([[0.0, 0.0], [0.01, 0.0], [5.0, 5.0], [5.0, 5.01]], requires_grad=True)
    pos, neg = _masks()
    loss, stats = TripletLoss()(emb, pos, neg)
    assert loss.item() == 0.0 and stats["num_non_zero"] == 0
    loss.backward()


def _training_set():
    positions = [[0, 0], [3, 0], [6, 0], [200, 0], [203, 0], [400, 0], [1000, 0]]
    n = len(positions)
    run = RunScans(
        "r",
        [f"e/r/{i}.bin" for i in range(n)],
        np.arange(n, dtype=np.int64),
        np.asarray(positions, float),
    )
    return build_training_set("e", [run], OXFORD_THRESHOLDS)


def test_sampler_guarantees_a_positive_for_every_element():
    ts = _training_set()
    sampler = PairBatchSampler(ts, 4, np.random.default_rng(0))
    batches = sampler.epoch()
    assert batches
    for ids in batches:
        pos, _ = masks(ts, ids)
        assert pos.any(dim=1).all()
    used = np.concatenate(batches)
    assert 5 not in used and 6 not in used  # scans without positives never appear


def test_masks_follow_the_thresholds():
    ts = _training_set()
    clouds = np.zeros((len(ts), 8, 3), np.float32)
    batch = make_batch(ts, clouds, np.array([0, 1, 3, 5]))
    assert batch.positives.tolist() == [
        [False, True, False, False],
        [True, False, False, False],
        [False] * 4,
        [False] * 4,
    ]
    assert batch.negatives[0].tolist() == [False, False, True, True]
    assert not batch.negatives.diagonal().any()


def test_sampler_with_a_memory_share_puts_memory_pairs_in_every_batch():
    from clpr.training.memory import MemoryPair
    from clpr.training.mixing import mix

    new = _training_set()
    old = _training_set()
    clouds = np.zeros((len(new), 4, 3), np.float32)
    stored = [(MemoryPair("e", 0, 1), old, clouds[0], clouds[1])]
    stored += [(MemoryPair("e", 3, 4), old, clouds[3], clouds[4])]
    stored += [(MemoryPair("e", 2, 1), old, clouds[2], clouds[1])]
    data, _, _ = mix([(new, clouds)], stored)
    start = len(new)
    sampler = PairBatchSampler(data, 8, np.random.default_rng(0), start, 0.5)
    assert sampler.memory_pairs_per_batch() == 2
    for _ in range(3):
        batches = sampler.epoch()
        assert batches
        for ids in batches:
            memory = ids[ids >= start]
            assert len(memory) == 4 and len(set(memory.tolist())) == 4  # 2 distinct pairs
            assert all(memory[0::2] % 2 == start % 2) and all(memory[1::2] == memory[0::2] + 1)
            pos, _ = masks(data, ids)
            assert pos.any(dim=1).all()
        new_items = np.concatenate([ids[ids < start] for ids in batches])
        assert set(new_items.tolist()) <= set(range(5))  # every new pair once per epoch
    # without a share memory items are ordinary items (InCloud): each at most once an epoch
    plain = PairBatchSampler(data, 4, np.random.default_rng(0), start, None)
    assert plain.memory_pairs_per_batch() == 0
    drawn = np.concatenate(plain.epoch())
    _, counts = np.unique(drawn[drawn >= start], return_counts=True)
    assert counts.max() == 1
