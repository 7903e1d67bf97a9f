"""Distillation losses on embeddings, as pure functions (KDF's L_RKD and L_DKD, LwF's KL).

Scale. Embeddings of different backbones live on very different scales (LoGG3D-Net's are unit
vectors, MinkLoc3D's GeM descriptors are not normalised), and a softmax or a sigmoid at a fixed
temperature is then either nearly uniform (the term vanishes) or saturated. Both losses can
therefore measure their temperature in units of the *teacher's* scale (detached, the same for
teacher and student, so the targets stay fixed):

* ``dimension_distributions(..., scale="embedding")``: logits e / (T s_i), s_i the standard
  deviation of the teacher embedding i over its dimensions (softmax is shift-invariant, so the
  spread is what sets its sharpness): logits of spread 1/T whatever the backbone;
* ``soft_ranks(..., scale)``: differences of similarities divided by tau x the mean pairwise
  teacher distance of the batch.

``scale="none"`` is the raw form (InCloud's LwF: softmax(e / 2)).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

DIVERGENCES = ("skl", "kl", "js")
REDUCTIONS = ("mean", "sum")
SCALES = ("embedding", "none")


def embedding_scale(old: torch.Tensor) -> torch.Tensor:
    """(B, 1): the spread of each teacher embedding over its dimensions (never 0)."""
    return old.detach().float().std(dim=1, keepdim=True).clamp_min(1e-12)


def dimension_distributions(
    new: torch.Tensor, old: torch.Tensor, temperature: float, scale: str = "embedding"
) -> tuple[torch.Tensor, torch.Tensor]:
    """(log p_new, log q_old): log-softmax over the embedding dimensions, (B, D) each."""
    divisor = temperature * (embedding_scale(old) if scale == "embedding" else 1.0)
    return F.log_softmax(new / divisor, dim=1), F.log_softmax(old / divisor, dim=1)


def _kl_rows(log_a: torch.Tensor, log_b: torch.Tensor) -> torch.Tensor:
    """KL(a || b) per row."""
    return (log_a.exp() * (log_a - log_b)).sum(dim=1)


def divergence_rows(log_p: torch.Tensor, log_q: torch.Tensor, divergence: str) -> torch.Tensor:
    """Per-sample divergence between the student's p and the teacher's q, (B,).

    ``skl``: the paper's D_SKL = 1/2 (KL(q || p) + KL(p || q)); ``kl``: KL(q || p), LwF's
    direction; ``js``: Jensen-Shannon, 1/2 (KL(q || m) + KL(p || m)), m = (p + q) / 2."""
    if divergence == "kl":
        return _kl_rows(log_q, log_p)
    if divergence == "skl":
        return 0.5 * (_kl_rows(log_q, log_p) + _kl_rows(log_p, log_q))
    if divergence == "js":
        log_m = torch.logaddexp(log_p, log_q) - torch.log(torch.tensor(2.0, dtype=log_p.dtype))
        return 0.5 * (_kl_rows(log_q, log_m) + _kl_rows(log_p, log_m))
    raise ValueError(f"unknown divergence '{divergence}'")


def distribution_kd_loss(
    new: torch.Tensor,
    old: torch.Tensor,
    temperature: float,
    divergence: str = "skl",
    reduction: str = "mean",
    scale: str = "embedding",
) -> torch.Tensor:
    """KDF's L_DKD: the divergence of the per-sample distributions over the embedding
    dimensions, ``mean`` or ``sum`` (the paper's sum over i) over the batch."""
    log_p, log_q = dimension_distributions(new, old.detach(), temperature, scale)
    rows = divergence_rows(log_p, log_q, divergence)
    return rows.sum() if reduction == "sum" else rows.mean()


def _similarities(emb: torch.Tensor) -> torch.Tensor:
    """S = -||e_q - e_j||, with S(q, q) exactly 0 (cdist's matrix-product path is not)."""
    n = len(emb)
    eye = torch.eye(n, dtype=torch.bool, device=emb.device)
    return (-torch.cdist(emb, emb)).masked_fill(eye, 0.0)


def distance_scale(old: torch.Tensor) -> torch.Tensor:
    """The mean off-diagonal pairwise distance of the teacher's batch (a scalar, detached)."""
    n = len(old)
    with torch.no_grad():
        d = torch.cdist(old.float(), old.float())
        return (d.sum() / max(n * (n - 1), 1)).clamp_min(1e-12)


def soft_ranks(
    emb: torch.Tensor,
    tau: float,
    chunk: int = 32,
    exclude_query: bool = False,
) -> torch.Tensor:
    """R[q, i] = 1 + sum_{j != i} sigmoid((S(q, j) - S(q, i)) / tau), (N, N), as the paper's
    Eq. (soft ranking list): j = q is a term like any other (sigma(d_qi / tau) depends on the
    embeddings) and i = q has a rank too. ``exclude_query``: the earlier reading, j != q and
    R[q, q] := 1. Chunks of queries: memory O(chunk N^2), never N^3 D."""
    n = len(emb)
    sim = _similarities(emb)
    rows = []
    for start in range(0, n, chunk):
        q = torch.arange(start, min(start + chunk, n), device=emb.device)
        s = sim[q]  # (c, N)
        sig = torch.sigmoid((s[:, None, :] - s[:, :, None]) / tau)  # [c, i, j]
        # j != i without a mask: the j = i term is sigmoid(0) = 1/2 exactly and its gradient is
        # zero (its argument is identically 0), so it is subtracted as a constant (measured:
        # the (c, N, N) mask and product were half of the loss's time at batch 256).
        total = sig.sum(dim=2) - 0.5
        if exclude_query:
            total = total - sig[torch.arange(len(q)), :, q]  # j != q
        rows.append(1.0 + total)
    ranks = torch.cat(rows)
    if exclude_query:
        not_self = ~torch.eye(n, dtype=torch.bool, device=emb.device)
        ranks = ranks.masked_fill(~not_self, 1.0)
    return ranks


def ranking_kd_loss(
    new: torch.Tensor,
    old: torch.Tensor,
    tau: float,
    scale: str = "none",
    exclude_query: bool = False,
) -> torch.Tensor:
    """KDF's L_RKD = (1 / N^3) sum_q sum_i |R_new(q, i) - R_old(q, i)|; ``scale="distance"``
    measures tau in units of the teacher batch's mean pairwise distance."""
    n = len(new)
    effective = tau * (float(distance_scale(old)) if scale == "distance" else 1.0)
    with torch.no_grad():
        target = soft_ranks(old, effective, exclude_query=exclude_query)
    ranks = soft_ranks(new, effective, exclude_query=exclude_query)
    return (ranks - target).abs().sum() / n**3
