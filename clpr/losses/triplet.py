"""Triplet margin loss on positive/negative masks, with batch-hard or batch-all mining.

Batch-hard (MinkLoc3D / InCloud ``HardTripletMinerWithMasks`` + PML ``TripletMarginLoss`` with
``swap=True`` and ``AvgNonZeroReducer``): per anchor with >= 1 positive and >= 1 negative, the
farthest positive and the nearest negative; loss [d(a,p) - min(d(a,n), d(p,n)) + m]_+ averaged over
the non-zero terms. Batch-all: every valid (a, p, n) triplet, averaged over the non-zero ones —
the switch for small CPU batches where batch-hard stalls at the margin. Written here (a dozen
lines of torch) rather than through PML because the masks are not class labels; the test suite
checks it against hand-computed values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch


@dataclass(frozen=True)
class TripletLoss:
    margin: float = 0.2
    swap: bool = True
    mining: Literal["hard", "all"] = "hard"

    def __call__(self, emb: torch.Tensor, positives: torch.Tensor, negatives: torch.Tensor):
        dist = torch.cdist(emb, emb)  # (B, B) Euclidean, embeddings not normalised
        if self.mining == "hard":
            return self._hard(dist, positives, negatives)
        return self._all(dist, positives, negatives)

    def _hard(self, dist, positives, negatives):
        valid = positives.any(1) & negatives.any(1)
        anchors = torch.nonzero(valid).squeeze(1)
        big = dist.detach().max() + 1.0
        hardest_pos = torch.where(positives, dist.detach(), -1.0).argmax(1)[anchors]
        hardest_neg = torch.where(negatives, dist.detach(), big).argmin(1)[anchors]
        d_ap, d_an = dist[anchors, hardest_pos], dist[anchors, hardest_neg]
        if self.swap:
            d_an = torch.minimum(d_an, dist[hardest_pos, hardest_neg])
        return self._reduce(torch.relu(d_ap - d_an + self.margin), len(anchors))

    def _all(self, dist, positives, negatives):
        a, p, n = torch.nonzero(positives[:, :, None] & negatives[:, None, :], as_tuple=True)
        d_an = dist[a, n]
        if self.swap:
            d_an = torch.minimum(d_an, dist[p, n])
        return self._reduce(torch.relu(dist[a, p] - d_an + self.margin), len(a))

    @staticmethod
    def _reduce(terms: torch.Tensor, num_triplets: int):
        nonzero = terms > 0
        loss = terms[nonzero].mean() if nonzero.any() else terms.sum() * 0.0
        stats = {
            "num_triplets": num_triplets,
            "num_non_zero": int(nonzero.sum()),
            "non_zero_share": float(nonzero.float().mean()) if num_triplets else 0.0,
        }
        return loss, stats
