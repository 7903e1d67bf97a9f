"""Rehearsal enhancement (after KDF+, arXiv 2511.15597): during a new step every replayed pair's
place loss is asked to fall a little below what the previous step's model gave it.

Per replayed anchor a of the batch, the triplet (a, p, n) is fixed by the *teacher's* distances
(its farthest positive and nearest negative in the batch, batch-hard mining), so both losses are
of the same triplet: l(E) = [d_E(a, p) - d_E(a, n) + m]_+. The term is
mean_a [l(student) - (1 - decrease) l(teacher)]_+ : zero once the student is ``decrease`` (a share)
better than the teacher on that pair; a pair the teacher solved (l = 0) asks the student to keep
it solved.
"""

from __future__ import annotations

import torch


def fixed_triplets(old: torch.Tensor, positives, negatives, anchors: torch.Tensor):
    """(anchors with a positive and a negative, their hardest positive, nearest negative) under
    the teacher's distances."""
    dist = torch.cdist(old, old)
    valid = anchors & positives.any(1) & negatives.any(1)
    rows = torch.nonzero(valid).squeeze(1)
    big = dist.max() + 1.0
    hardest_pos = torch.where(positives, dist, -1.0).argmax(1)[rows]
    nearest_neg = torch.where(negatives, dist, big).argmin(1)[rows]
    return rows, hardest_pos, nearest_neg


def triplet_losses(emb: torch.Tensor, rows, pos, neg, margin: float) -> torch.Tensor:
    d_ap = (emb[rows] - emb[pos]).norm(dim=1)
    d_an = (emb[rows] - emb[neg]).norm(dim=1)
    return torch.relu(d_ap - d_an + margin)


def rehearsal_loss(
    new: torch.Tensor,
    old: torch.Tensor,
    positives: torch.Tensor,
    negatives: torch.Tensor,
    replayed: torch.Tensor,
    margin: float,
    *,
    decrease: float,
) -> torch.Tensor:
    """The term above over the batch's replayed anchors (0 with grad when there are none)."""
    rows, pos, neg = fixed_triplets(old.detach(), positives, negatives, replayed)
    if len(rows) == 0:
        return new.sum() * 0.0
    target = (1.0 - decrease) * triplet_losses(old.detach(), rows, pos, neg, margin)
    return torch.relu(triplet_losses(new, rows, pos, neg, margin) - target).mean()
