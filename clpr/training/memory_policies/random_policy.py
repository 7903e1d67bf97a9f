"""``random``: anchors in random order, a random free positive each (InCloud's rule, kept by the
KDF paper); eviction at random. The default; it needs no embeddings."""

from __future__ import annotations

from clpr.registry import register
from clpr.training.memory_policies import MemoryPolicy, random_pairs


@register("memory_policies", "random")
class RandomPolicy(MemoryPolicy):
    needs_embeddings = False

    def select(self, cand, count, stored, rng):
        return random_pairs(cand.env, cand.ts, count, rng)
