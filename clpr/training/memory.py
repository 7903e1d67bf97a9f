"""Replay memory: anchor-positive pairs of past environments, balanced across environments.

A component of its own (not a method): the data pipeline mixes its pairs into training batches,
so any continual method gets replay for free. Capacity is in *pairs* (InCloud: 256 pairs = 512
clouds). After learning environment k of K seen so far, every environment keeps an equal share
of the capacity; InCloud's replacement always evicted the first environment (anchors.md section
4), this one evicts at random from whichever environments exceed their share.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clpr.data.records import TrainingSet
from clpr.errors import ClprError


@dataclass
class MemoryPair:
    env: str
    anchor: int  # index in that environment's TrainingSet
    positive: int


@dataclass
class ReplayMemory:
    capacity: int = 256  # pairs
    pairs: list[MemoryPair] = field(default_factory=list)
    envs: list[str] = field(default_factory=list)

    def quotas(self, envs: list[str]) -> dict[str, int]:
        """Equal shares; the first environments get the remainder (deterministic)."""
        base, extra = divmod(self.capacity, len(envs))
        return {e: base + (1 if i < extra else 0) for i, e in enumerate(envs)}

    def update(self, env: str, ts: TrainingSet, rng: np.random.Generator) -> None:
        """After training on ``env``: shrink every stored environment to its new quota (random
        eviction), then fill ``env``'s quota with random pairs, no cloud used twice."""
        if self.capacity <= 0:
            return
        if env in self.envs:
            raise ClprError(f"replay memory already holds environment '{env}'")
        envs = self.envs + [env]
        quota = self.quotas(envs)
        kept = []
        for e in self.envs:
            mine = [p for p in self.pairs if p.env == e]
            keep = rng.choice(len(mine), size=min(quota[e], len(mine)), replace=False)
            kept += [mine[i] for i in sorted(keep)]
        self.pairs = kept + self._sample(env, ts, quota[env], rng)
        self.envs = envs

    @staticmethod
    def _sample(env: str, ts: TrainingSet, count: int, rng) -> list[MemoryPair]:
        used: set[int] = set()
        out = []
        for a in rng.permutation(np.flatnonzero(ts.positives.counts() > 0)):
            if len(out) == count:
                break
            if a in used:
                continue
            free = [p for p in ts.positives[a] if p not in used]
            if not free:
                continue
            p = int(rng.choice(free))
            used.update((int(a), p))
            out.append(MemoryPair(env, int(a), p))
        return out

    def counts(self) -> dict[str, int]:
        return {e: sum(p.env == e for p in self.pairs) for e in self.envs}

    def state_dict(self) -> dict:
        return {
            "capacity": self.capacity,
            "envs": list(self.envs),
            "pairs": [(p.env, p.anchor, p.positive) for p in self.pairs],
        }

    def load_state_dict(self, state: dict) -> None:
        self.capacity, self.envs = state["capacity"], list(state["envs"])
        self.pairs = [MemoryPair(*p) for p in state["pairs"]]
