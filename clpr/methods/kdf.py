"""KDF (ranking-aware Knowledge Distillation and Fusion), as the paper specifies it.

L = L_PR + lambda(e) (L_RKD + L_DKD), and retrieval with the fused descriptor old (+) new.

* L_RKD (ranking KD): with similarities S(q, j) = -||e_q - e_j|| in the batch, the soft rank of
  i for query q is R(q, i) = 1 + sum_{j != i, q} sigmoid((S(q, j) - S(q, i)) / tau);
  L = (1 / N^3) sum_q sum_{i != q} |R_new(q, i) - R_old(q, i)|. j = q is excluded (q is always its
  own nearest neighbour; including it only adds a constant), as is i = q. Computed in chunks of
  queries: memory O(chunk * N^2), never an N^3 x D tensor.
* L_DKD (distribution KD): the paper's "D_SKL(E_old || E_new)" on embeddings. We use the LwF
  lineage's distribution (softmax over the embedding dimensions at temperature T = 2, per sample):
  it is defined for every sample without a batch-dependent normaliser, and it is what "KL on
  embeddings" means in the methods KDF compares with. Symmetric KL by default, `kl` and `js` as
  Table IV's variants; mean over the batch.
* Knowledge fusion: after a step, retrieval uses concat(teacher(x), model(x)) (the previous and the
  new model); each half is used as is (InCloud evaluates raw Euclidean distances).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Optional

import torch
import torch.nn.functional as F
from torch import nn

from clpr.methods.base import Method, StepContext, relaxation, teacher_embedding
from clpr.registry import register


def soft_ranks(emb: torch.Tensor, tau: float, chunk: int = 32) -> torch.Tensor:
    """R[q, i] for all q, i (diagonal set to 1), (N, N)."""
    n = len(emb)
    sim = -torch.cdist(emb, emb)  # (N, N)
    rows = []
    idx = torch.arange(n, device=emb.device)
    for start in range(0, n, chunk):
        q = idx[start : start + chunk]
        s = sim[q]  # (c, N)
        # diff[c, i, j] = S(q, j) - S(q, i)
        sig = torch.sigmoid((s[:, None, :] - s[:, :, None]) / tau)
        keep = torch.ones(len(q), n, n, dtype=torch.bool, device=emb.device)
        keep &= ~torch.eye(n, dtype=torch.bool, device=emb.device)[None]  # j != i
        keep[torch.arange(len(q)), :, q] = False  # j != q
        rows.append(1.0 + (sig * keep).sum(dim=2))
    ranks = torch.cat(rows)
    return ranks.masked_fill(torch.eye(n, dtype=torch.bool, device=emb.device), 1.0)


def ranking_kd_loss(new: torch.Tensor, old: torch.Tensor, tau: float) -> torch.Tensor:
    n = len(new)
    with torch.no_grad():
        target = soft_ranks(old, tau)
    return (soft_ranks(new, tau) - target).abs().sum() / n**3


def distribution_kd_loss(
    new: torch.Tensor, old: torch.Tensor, temperature: float, divergence: str
) -> torch.Tensor:
    log_p, log_q = F.log_softmax(new / temperature, 1), F.log_softmax(old / temperature, 1)
    p, q = log_p.exp(), log_q.exp()

    def kl(log_a, log_b, a):  # KL(a || b), mean over the batch
        return (a * (log_a - log_b)).sum(dim=1).mean()

    if divergence == "kl":
        return kl(log_q, log_p, q)  # KL(old || new), LwF's direction
    if divergence == "skl":
        return kl(log_q, log_p, q) + kl(log_p, log_q, p)
    if divergence == "js":
        log_m = torch.log(0.5 * (p + q))
        return 0.5 * (kl(log_q, log_m, q) + kl(log_p, log_m, p))
    raise ValueError(f"unknown divergence '{divergence}'")


@register("methods", "kdf")
class KDF(Method):
    @dataclass
    class Params:
        weight: float = 1.0  # lambda0 of the decaying distillation weight
        decay: bool = True
        tau: float = 0.1  # soft-rank temperature on Euclidean similarities
        temperature: float = 2.0  # L_DKD softmax temperature
        divergence: str = "skl"  # skl | kl | js (paper Table IV)
        rkd: bool = True  # paper Table V switches
        dkd: bool = True
        fusion: bool = True

    def __init__(self, params: "KDF.Params") -> None:
        if params.divergence not in ("skl", "kl", "js"):
            from clpr.errors import ClprError

            raise ClprError(
                f"method 'kdf': divergence must be skl, kl or js, got '{params.divergence}'"
            )
        super().__init__(params)

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if ctx.teacher is None:
            return {}
        p = self.params
        factor = p.weight * (relaxation(ctx.epoch, ctx.epochs) if p.decay else 1.0)
        old = teacher_embedding(ctx, batch)
        terms = {}
        if p.rkd:
            terms["rkd"] = factor * ranking_kd_loss(out.embedding, old, p.tau)
        if p.dkd:
            terms["dkd"] = factor * distribution_kd_loss(
                out.embedding, old, p.temperature, p.divergence
            )
        return terms

    def before_step(self, ctx: StepContext) -> None:
        # The teacher of this step is the model whose evaluation descriptors were cached last
        # step: reuse them for the old half of the fused descriptor (exact, halves evaluation).
        self._teacher_cache, self._model_cache = getattr(self, "_model_cache", {}), {}

    def describe(
        self, model: nn.Module, teacher: Optional[nn.Module], clouds: torch.Tensor
    ) -> torch.Tensor:
        new = model(clouds).embedding
        if not self.params.fusion:
            return new
        key = hashlib.blake2b(clouds.detach().cpu().numpy().tobytes(), digest_size=16).digest()
        if not hasattr(self, "_model_cache"):
            self._teacher_cache, self._model_cache = {}, {}
        self._model_cache[key] = new.detach()
        if teacher is None:
            return new
        old = self._teacher_cache.get(key)
        if old is None or old.device != new.device:
            old = teacher(clouds).embedding
        return torch.cat([old, new], dim=1)
