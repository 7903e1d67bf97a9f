"""``coverage``: representative, diverse and uncertain scans, spread over the environment (after
LifelongPR, Zou et al. 2025, arXiv 2507.10034, and its public code: facts taken, code not).

LifelongPR clusters the candidates (k-means on embedding and x, y; at most 20 clusters of at least
50 scans), scores each scan by representativeness (similarity to its cluster centre), diversity
(1 - mean similarity to its cluster), uncertainty (1 - similarity to an augmented copy) and its
similarity to the memory, keeps the 50 best of each cluster and fills the quota round-robin over
the clusters, best first; old environments are pruned by diversity and uncertainty.

What clpr does differently (docs/methods.md): the memory term *rewards novelty* (1 - the largest
similarity to what is already chosen or stored) where LifelongPR's code adds the similarity, and
it is updated after every pick; the quota is filled greedily by base score + novelty over all
kept candidates rather than round-robin (a cluster of near-duplicates would give a duplicate at
each of its turns; novelty keeps duplicates out while distinct places are left); the partner
is a random free positive (LifelongPR's histogram heuristic aside); pruning drops, one at a time,
the stored pair with the lowest diversity + uncertainty. Similarities are cosines mapped to
[0, 1] as in LifelongPR.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.vq import kmeans2

from clpr.registry import register
from clpr.training.memory_policies import MemoryPolicy, anchors_with_positives, take_pairs, unit


def similarity(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cosine similarity of unit rows mapped to [0, 1]."""
    return (a @ b.T + 1.0) / 2.0


def uncertainty(emb: np.ndarray, aug: np.ndarray | None) -> np.ndarray:
    if aug is None:
        return np.zeros(len(emb))
    return 1.0 - (np.sum(unit(emb) * unit(aug), axis=1) + 1.0) / 2.0


def cluster_scores(x: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Representativeness + diversity of every unit row within its cluster."""
    score = np.zeros(len(x))
    for c in np.unique(labels):
        idx = np.flatnonzero(labels == c)
        sims = similarity(x[idx], x[idx])
        centre = unit(x[idx].mean(0, keepdims=True))
        represent = similarity(x[idx], centre)[:, 0]
        others = (sims.sum(1) - np.diag(sims)) / max(len(idx) - 1, 1)
        score[idx] = represent + (1.0 - others if len(idx) > 1 else 0.0)
    return score


@register("memory_policies", "coverage")
class Coverage(MemoryPolicy):
    needs_augmented = True

    @dataclass
    class Params:
        clusters: int = 20  # at most (LifelongPR's max_K_cluster)
        per_cluster: int = 50  # scans per cluster at least, candidates kept per cluster
        position_weight: float = 1.0  # standardised positions beside the unit embedding
        novelty_weight: float = 1.0  # of 1 - the largest similarity to what is chosen/stored

    def _clusters(self, x, positions, rng) -> np.ndarray:
        p = self.params
        k = max(1, min(p.clusters, len(x) // max(p.per_cluster, 1)))
        if k == 1:
            return np.zeros(len(x), int)
        pos = positions - positions.mean(0)
        pos = pos / max(float(pos.std()), 1e-12) * p.position_weight
        features = np.concatenate([x, pos], axis=1)
        _, labels = kmeans2(features, k, seed=int(rng.integers(2**31)), minit="++")
        return labels

    def select(self, cand, count, stored, rng):
        ts = cand.ts
        anchors = anchors_with_positives(ts)
        if count <= 0 or len(anchors) == 0:
            return []
        x = unit(cand.embeddings.astype(np.float64))
        labels = self._clusters(x[anchors], ts.positions[anchors].astype(float), rng)
        base = cluster_scores(x[anchors], labels)
        base += uncertainty(cand.embeddings[anchors], _rows(cand.augmented, anchors))
        # the best per_cluster of each cluster are the candidates
        pool = []
        for c in np.unique(labels):
            idx = np.flatnonzero(labels == c)
            pool += list(idx[np.argsort(-base[idx], kind="stable")][: self.params.per_cluster])
        chosen = [] if stored is None else list(unit(stored.astype(np.float64)))
        used: set[int] = set()
        out = []

        def partner(a, free):
            return int(rng.choice(free))

        while len(out) < count and pool:
            picked = self._pick(pool, x[anchors], base, chosen, self.params.novelty_weight)
            pool.remove(picked)
            pair = take_pairs(cand.env, ts, [anchors[picked]], 1, partner, used)
            if pair:
                out += pair
                chosen += [x[pair[0].anchor], x[pair[0].positive]]
        if len(out) < count:  # the kept candidates ran out: the rest at random
            out += take_pairs(
                cand.env, ts, rng.permutation(anchors), count - len(out), partner, used
            )
        return out

    @staticmethod
    def _pick(pool, x, base, chosen, weight) -> int:
        """The candidate with the best base score + novelty against everything chosen so far."""
        if not chosen:
            return pool[int(np.argmax(base[pool]))]
        novelty = 1.0 - similarity(x[pool], np.stack(chosen)).max(1)
        return pool[int(np.argmax(base[pool] + weight * novelty))]

    def keep(self, pairs, count, embeddings, augmented, rng):
        if embeddings is None or len(pairs) <= count:
            return super().keep(pairs, count, embeddings, augmented, rng)
        x = unit(embeddings[:, 0].astype(np.float64))
        unsure = uncertainty(embeddings[:, 0], None if augmented is None else augmented[:, 0])
        alive = list(range(len(pairs)))
        while len(alive) > count:
            sims = similarity(x[alive], x[alive])
            np.fill_diagonal(sims, 0.0)
            score = (1.0 - sims.max(1)) + unsure[alive]
            alive.pop(int(np.argmin(score)))
        return [pairs[i] for i in alive]


def _rows(values, rows):
    return None if values is None else values[rows]
