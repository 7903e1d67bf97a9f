"""``loss_aware``: harder pairs are drawn more often, every part of the environment keeps its share
(after KDF+, Wang et al. 2025, "Learning from Mistakes: Loss-Aware Memory Enhanced Continual
Learning for LiDAR Place Recognition", arXiv 2511.15597; no code is public, the abstract is all
we have: difficulty from each candidate's loss, drawn with higher probability for harder ones,
"while keeping distributional coverage").

What clpr does (docs/methods.md):
* difficulty of a pair (a, p): its triplet loss under the model that has just learnt the
  environment, against a's nearest true negative among all the environment's scans,
  [d(a, p) - min_n d(a, n) + margin]_+ (the place loss's margin);
* coverage: the anchors are split into spatial regions (k-means on positions, one region per
  ``pairs_per_region`` pairs of the quota); each region gets a share of the quota proportional
  to its size, so hard pairs cannot all come from one stretch of road;
* within a region anchors are drawn without replacement with probability proportional to their
  hardest pair's loss plus ``floor`` x the mean loss (a pair the model already solves can still
  be drawn: without it the memory would hold only the few hard places);
* the partner is the anchor's hardest free positive; eviction stays random.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.vq import kmeans2
from scipy.spatial.distance import cdist

from clpr.registry import register
from clpr.training.memory_policies import MemoryPolicy, anchors_with_positives, take_pairs


def pair_losses(ts, embeddings: np.ndarray, margin: float) -> dict[int, dict[int, float]]:
    """{anchor: {positive: triplet loss against the anchor's nearest true negative}}."""
    dist = cdist(embeddings, embeddings)
    out = {}
    for a in anchors_with_positives(ts):
        negative = np.ones(len(ts), bool)
        negative[ts.non_negatives[a]] = False
        negative[a] = False
        nearest = dist[a, negative].min() if negative.any() else np.inf
        out[int(a)] = {
            int(p): max(0.0, float(dist[a, p] - nearest + margin)) for p in ts.positives[a]
        }
    return out


def region_quotas(labels: np.ndarray, count: int) -> dict[int, int]:
    """``count`` split over regions in proportion to their sizes (largest remainder)."""
    regions, sizes = np.unique(labels, return_counts=True)
    exact = count * sizes / sizes.sum()
    quota = np.floor(exact).astype(int)
    for i in np.argsort(-(exact - quota), kind="stable")[: count - quota.sum()]:
        quota[i] += 1
    return {int(r): int(q) for r, q in zip(regions, quota)}


def weighted_order(items: np.ndarray, weights: np.ndarray, rng) -> np.ndarray:
    """A draw of all ``items`` without replacement, each next one with probability
    proportional to its weight (Efraimidis-Spirakis keys)."""
    keys = np.log(rng.random(len(items))) / weights
    return items[np.argsort(-keys, kind="stable")]


@register("memory_policies", "loss_aware")
class LossAware(MemoryPolicy):
    @dataclass
    class Params:
        margin: float = 0.2  # of the difficulty's triplet loss (the place loss's default)
        floor: float = 0.1  # an easy pair's weight, in units of the mean loss
        pairs_per_region: int = 4  # spatial regions: one per this many pairs of the quota

    def select(self, cand, count, stored, rng):
        ts, p = cand.ts, self.params
        losses = pair_losses(ts, cand.embeddings, p.margin)
        anchors = np.array(sorted(losses), dtype=np.int64)
        if count <= 0 or len(anchors) == 0:
            return []
        hardest = np.array([max(losses[a].values()) for a in anchors])
        weights = hardest + p.floor * max(hardest.mean(), 1e-6)
        regions = min(len(anchors), max(1, count // max(p.pairs_per_region, 1)))
        seed = int(rng.integers(2**31))
        if regions > 1:
            _, labels = kmeans2(ts.positions[anchors].astype(float), regions, seed=seed, minit="++")
        else:
            labels = np.zeros(len(anchors), int)

        def partner(a, free):
            return max(free, key=lambda q: losses[a][q])

        used: set[int] = set()
        out = []
        orders = {}
        for region, quota in region_quotas(labels, count).items():
            mine = labels == region
            orders[region] = weighted_order(anchors[mine], weights[mine], rng)
            out += take_pairs(cand.env, ts, orders[region], quota, partner, used)
        if len(out) < count:  # a region ran out of free clouds: the rest from anywhere
            rest = weighted_order(anchors, weights, rng)
            out += take_pairs(cand.env, ts, rest, count - len(out), partner, used)
        return out
