import numpy as np
import pytest

from clpr.data.layout import OXFORD_THRESHOLDS
from clpr.data.pointnetvlad import RunScans
from clpr.data.tuples import build_training_set
from clpr.errors import ClprError
from clpr.training.memory import ReplayMemory


def _env(name, n=400):
    # pairs of scans 3 m apart, pairs 100 m apart: every scan has exactly one positive
    positions = [[100.0 * (i // 2) + 3.0 * (i % 2), 0.0] for i in range(n)]
    run = RunScans("r", [f"{name}/{i}.bin" for i in range(n)], np.arange(n), np.asarray(positions))
    return build_training_set(name, [run], OXFORD_THRESHOLDS)


def test_memory_stays_balanced_across_environments():
    rng = np.random.default_rng(0)
    memory = ReplayMemory(256)
    for env in ["oxford", "dcc", "riverside", "inhouse"]:
        memory.update(env, _env(env, n=600), rng)
        counts = memory.counts()
        assert sum(counts.values()) == 256
        assert max(counts.values()) - min(counts.values()) <= 1
    # InCloud's buffer at this point holds 43 Oxford / 128 DCC / 85 Riverside pairs: env 1 evicted
    assert memory.counts() == {"oxford": 64, "dcc": 64, "riverside": 64, "inhouse": 64}


def test_pairs_are_true_positives_and_no_cloud_is_used_twice():
    ts = _env("a")
    memory = ReplayMemory(100)
    memory.update("a", ts, np.random.default_rng(1))
    clouds = [c for p in memory.pairs for c in (p.anchor, p.positive)]
    assert len(clouds) == len(set(clouds)) == 200
    assert all(p.positive in ts.positives[p.anchor] for p in memory.pairs)


def test_eviction_is_random_not_first_in():
    memory = ReplayMemory(10)
    memory.update("a", _env("a"), np.random.default_rng(2))
    first = {p.anchor for p in memory.pairs}
    memory.update("b", _env("b"), np.random.default_rng(3))
    kept = {p.anchor for p in memory.pairs if p.env == "a"}
    assert len(kept) == 5 and kept <= first


def test_small_environment_and_state_round_trip():
    memory = ReplayMemory(256)
    memory.update("tiny", _env("tiny", n=20), np.random.default_rng(0))
    assert memory.counts() == {"tiny": 10}  # only 10 disjoint pairs exist
    clone = ReplayMemory()
    clone.load_state_dict(memory.state_dict())
    assert clone.state_dict() == memory.state_dict()
    with pytest.raises(ClprError, match="already holds environment 'tiny'"):
        memory.update("tiny", _env("tiny", n=20), np.random.default_rng(0))


def test_zero_capacity_is_no_memory():
    memory = ReplayMemory(0)
    memory.update("a", _env("a"), np.random.default_rng(0))
    assert memory.pairs == [] and memory.counts() == {}
