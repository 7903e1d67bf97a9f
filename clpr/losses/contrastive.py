"""Contrastive losses of the CCL / MICL lineage, as pure functions on tensors.

* ``asymmetric_contrastive_loss`` (CCL, anchors.md section 5): InfoNCE of each query (the query
  encoder's projection of a batch element) against the key encoder's projection of its pair
  partner, with K negatives drawn from a bank of key features that are true negatives of the
  query; the query/key swap (queries = [anchors; positives], keys = [positives; anchors]) is the
  partner relation itself.
* ``mutual_info_loss`` (MICL): per-anchor InfoNCE with the *mean* over the positives.
* ``similarity_distribution_kd`` (CCL's KD): KL between the row-softmax distributions of the old and
  new batch similarity matrices. The diagonal is excluded with -inf logits; CCL multiplies it by
  zero instead, which leaves a logit of 0 (anchors.md section 5).

Written here rather than taken from pytorch-metric-learning: the positives/negatives are masks
from geometry, not class labels, and the bank is indexed by dataset element.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class Projector(nn.Module):
    """CCL's projection head: Linear(D, D, no bias) - BN - ReLU - Linear(D, out), L2-normalised."""

    def __init__(self, dim: int, out: int = 128) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(dim, dim, bias=False), nn.BatchNorm1d(dim), nn.ReLU(), nn.Linear(dim, out)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.net(x), dim=1)


def sample_negatives(allowed: torch.Tensor, count: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Up to ``count`` random allowed columns per row of ``allowed`` (B, M): (index (B, k),
    valid (B, k)), k = min(count, M); rows with fewer allowed columns are padded invalid."""
    k = min(count, allowed.shape[1])
    scores = torch.rand(allowed.shape, device=allowed.device).masked_fill(~allowed, -1.0)
    top, index = scores.topk(k, dim=1)
    return index, top >= 0


def asymmetric_contrastive_loss(
    queries: torch.Tensor,
    keys: torch.Tensor,
    partner: torch.Tensor,
    bank: torch.Tensor,
    allowed: torch.Tensor,
    num_negatives: int = 1000,
    *,
    temperature: float = 0.07,
) -> torch.Tensor:
    """``queries`` (B, d) and ``keys`` (B, d) L2-normalised; ``partner[i]``: the batch index of i's
    positive key; ``bank`` (M, d) key features; ``allowed[i, m]``: bank entry m is a true negative
    of query i. Mean over queries of -log softmax(positive logit)."""
    positive = (queries * keys[partner]).sum(dim=1, keepdim=True)  # (B, 1)
    index, valid = sample_negatives(allowed, num_negatives)
    negative = torch.einsum("bd,bkd->bk", queries, bank[index])
    negative = negative.masked_fill(~valid, float("-inf"))
    logits = torch.cat([positive, negative], dim=1) / temperature
    target = torch.zeros(len(queries), dtype=torch.long, device=queries.device)
    return F.cross_entropy(logits, target)


def mutual_info_loss(
    anchors: torch.Tensor,
    targets: torch.Tensor,
    positives: torch.Tensor,
    negatives: torch.Tensor,
    temperature: float = 0.07,
) -> torch.Tensor:
    """MICL's InfoNCE: -mean_i log[ mean_{p in P_i} A_ip / (mean_{p in P_i} A_ip + sum_{n in N_i}
    A_in) ], A_ij = exp(<a_i, t_j> / tau), over anchors with >= 1 positive and >= 1 negative (zero
    when there is none). Computed in log space (logsumexp) for stability."""
    valid = positives.any(1) & negatives.any(1)
    if not valid.any():
        return anchors.sum() * 0.0
    logits = anchors @ targets.T / temperature  # (B, B)
    neg_inf = torch.tensor(float("-inf"), device=logits.device, dtype=logits.dtype)
    pos_lse = torch.where(positives, logits, neg_inf).logsumexp(1)
    log_mean_pos = pos_lse - positives.sum(1).clamp(min=1).log()
    neg_lse = torch.where(negatives, logits, neg_inf).logsumexp(1)
    denominator = torch.logaddexp(log_mean_pos, neg_lse)
    return -(log_mean_pos - denominator)[valid].mean()


def similarity_distribution_kd(
    new: torch.Tensor, old: torch.Tensor, temperature: float = 0.1
) -> torch.Tensor:
    """(1/B) sum_i KL(q_i || p_i), q/p the row softmax of the old/new similarity matrices of
    L2-normalised features at ``temperature``, the diagonal excluded."""
    if len(new) < 2:
        return new.sum() * 0.0
    eye = torch.eye(len(new), dtype=torch.bool, device=new.device)
    log_p = F.log_softmax((new @ new.T / temperature).masked_fill(eye, float("-inf")), dim=1)
    log_q = F.log_softmax((old @ old.T / temperature).masked_fill(eye, float("-inf")), dim=1)
    q = log_q.exp()
    # 0 * (-inf - -inf) on the diagonal is nan; those terms are zero by definition
    terms = torch.where(eye, torch.zeros_like(q), q * (log_q - log_p))
    return terms.sum(dim=1).mean()
