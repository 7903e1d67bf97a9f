"""The engine's replay-memory update with an embedding policy (clpr.engine.memory_update)."""

from types import SimpleNamespace

import numpy as np
import torch

from clpr.data.layout import OXFORD_THRESHOLDS
from clpr.data.pointnetvlad import RunScans
from clpr.data.tuples import build_training_set
from clpr.engine.memory_update import MemoryUpdater, embed
from clpr.training.augment import AugmentConfig
from clpr.training.memory import ReplayMemory
from clpr.training.memory_policies import build_policy


class CountingModel(torch.nn.Module):
    """A fixed projection of a cloud's mean point; counts every cloud it embeds."""

    def __init__(self):
        super().__init__()
        self.proj = torch.nn.Linear(3, 4)
        self.seen = 0

    def forward(self, x):
        self.seen += len(x)
        return SimpleNamespace(embedding=self.proj(x.mean(dim=1)))


def _environment(name, n_places, rng):
    """Two scans 3 m apart at each of ``n_places`` places 100 m apart, random clouds."""
    n = 2 * n_places
    positions = np.array([[100.0 * (i // 2) + 3.0 * (i % 2), 0.0] for i in range(n)])
    run = RunScans("r", [f"{name}/{i}.bin" for i in range(n)], np.arange(n), positions)
    clouds = rng.normal(size=(n, 32, 3)).astype(np.float32)
    return SimpleNamespace(train=build_training_set(name, [run], OXFORD_THRESHOLDS), clouds=clouds)


class SpyPolicy:
    """The coverage policy, recording what ``select`` is given as the stored embeddings."""

    def __init__(self):
        self.inner = build_policy("coverage", {})
        self.stored = []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def select(self, cand, count, stored, rng):
        self.stored.append(None if stored is None else stored.copy())
        return self.inner.select(cand, count, stored, rng)


def _run_two_steps(capacity):
    gen = np.random.default_rng(0)
    envs = {"a": _environment("a", 8, gen), "b": _environment("b", 8, gen)}
    torch.manual_seed(0)
    model, policy = CountingModel(), SpyPolicy()
    updater = MemoryUpdater(policy, seed=0, augment=AugmentConfig(), batch=5)
    memory, rng = ReplayMemory(capacity), np.random.default_rng(1)
    updater.after_step(memory, ["a"], envs, model, "cpu", 0, rng=rng)
    model.seen = 0
    updater.after_step(memory, ["b"], envs, model, "cpu", 1, rng=rng)
    return memory, envs, model, policy


def test_each_stored_cloud_is_embedded_once_when_an_older_environment_is_cut():
    memory, envs, model, policy = _run_two_steps(capacity=4)
    assert [p.env for p in memory.pairs] == ["a", "a", "b", "b"]
    scans = len(envs["b"].clouds)
    # a's 4 stored pairs (8 clouds) for keep, plus their augmented copies (coverage), then b's
    # scans and their augmented copies; nothing embedded a second time for select
    assert model.seen == 8 + 8 + scans + scans
    kept = [envs["a"].clouds[i] for p in memory.pairs[:2] for i in (p.anchor, p.positive)]
    fresh = embed(model, np.stack(kept), "cpu", 5)
    np.testing.assert_allclose(policy.stored[-1], fresh, rtol=1e-6, atol=1e-6)


def test_stored_embeddings_of_an_environment_that_keeps_all_its_pairs():
    memory, envs, model, policy = _run_two_steps(capacity=16)
    a_pairs = [p for p in memory.pairs if p.env == "a"]
    assert len(a_pairs) == 8  # a's quota (8) holds all its places: nothing cut
    scans = len(envs["b"].clouds)
    assert model.seen == 16 + scans + scans  # no augmented copies of a: keep never ran
    kept = [envs["a"].clouds[i] for p in a_pairs for i in (p.anchor, p.positive)]
    np.testing.assert_allclose(
        policy.stored[-1], embed(model, np.stack(kept), "cpu", 5), rtol=1e-6, atol=1e-6
    )
