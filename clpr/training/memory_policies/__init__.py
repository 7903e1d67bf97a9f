"""Which pairs the replay memory keeps: ``memory.policy`` (random | loss_aware | coverage).

A policy is pure numpy. It sees an environment's training set with the embedding that the model
which has just learnt it gives every scan (``Candidates``; some policies also an augmented
copy's), and returns that environment's pairs; when the memory shrinks an older environment to
its new quota, it chooses which of its pairs stay (``keep``). The quotas (equal shares per
environment) stay the memory's (``ReplayMemory.quotas``); the embeddings are computed by the
engine (``clpr.engine.memory_update``). One policy per file, registered by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from clpr import registry
from clpr.data.records import TrainingSet
from clpr.training.memory import MemoryPair, ReplayMemory


@dataclass
class Candidates:
    """An environment's training scans as the model that just learnt it sees them."""

    env: str
    ts: TrainingSet
    embeddings: np.ndarray  # (N, D) float32, one per scan of ts
    augmented: Optional[np.ndarray] = None  # (N, D) of an augmented copy (``needs_augmented``)


class MemoryPolicy:
    needs_embeddings = True  # False: the engine computes nothing for it
    needs_augmented = False  # embeddings of an augmented copy of every scan too

    @dataclass
    class Params:
        pass

    def __init__(self, params) -> None:
        self.params = params

    def select(
        self,
        cand: Candidates,
        count: int,
        stored: Optional[np.ndarray],
        rng: np.random.Generator,
    ) -> list[MemoryPair]:
        """``count`` pairs of ``cand.env``, no cloud used twice; ``stored``: (M, D) embeddings
        of the clouds the memory keeps of other environments (None when it is empty)."""
        raise NotImplementedError

    def keep(
        self,
        pairs: list[MemoryPair],
        count: int,
        embeddings: Optional[np.ndarray],
        augmented: Optional[np.ndarray],
        rng: np.random.Generator,
    ) -> list[MemoryPair]:
        """``count`` of one environment's stored ``pairs`` ((K, 2, D) embeddings of anchor and
        positive under the current model). Default: at random, InCloud's rule."""
        keep = rng.choice(len(pairs), size=min(count, len(pairs)), replace=False)
        return [pairs[i] for i in sorted(keep)]


def build_policy(name: str, params: dict) -> MemoryPolicy:
    cls = registry.get("memory_policies", name)
    return cls(registry.validated_params(f"memory policy '{name}'", cls.Params, params))


def anchors_with_positives(ts: TrainingSet) -> np.ndarray:
    return np.flatnonzero(ts.positives.counts() > 0)


def take_pairs(
    env: str,
    ts: TrainingSet,
    order,
    count: int,
    positive: Callable[[int, list[int]], int],
    used: Optional[set[int]] = None,
) -> list[MemoryPair]:
    """Pairs from anchors in ``order`` until ``count``: an anchor already used or without a free
    positive is skipped; ``positive(anchor, free)`` picks its partner; no cloud is used twice."""
    used = set() if used is None else used
    out = []
    for a in order:
        if len(out) == count:
            break
        a = int(a)
        if a in used:
            continue
        free = [int(p) for p in ts.positives[a] if int(p) not in used]
        if not free:
            continue
        p = positive(a, free)
        used.update((a, p))
        out.append(MemoryPair(env, a, p))
    return out


def unit(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)


def random_pairs(env: str, ts: TrainingSet, count: int, rng) -> list[MemoryPair]:
    return ReplayMemory._sample(env, ts, count, rng)
