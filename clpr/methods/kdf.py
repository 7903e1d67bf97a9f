"""KDF (ranking-aware Knowledge Distillation and Fusion), as the paper specifies it.

L = L_PR + lambda(e) (L_RKD + L_DKD), and retrieval with the fused descriptor old (+) new.
The losses are in ``clpr.losses.distillation``; what is chosen where the paper is silent, and
why (docs/methods.md has the measurements):

* L_RKD: the paper's soft rank R(q, i) = 1 + sum_{j != i} sigmoid((S(q, j) - S(q, i)) / tau),
  S = -||e_q - e_j||, j = q included, L = (1 / N^3) sum_q sum_i |R_new - R_old|
  (``exclude_query: true`` is the earlier reading without j = q and i = q). ``tau`` is measured
  in units of the teacher batch's mean pairwise distance (``tau_scale: distance``) so that one
  value serves backbones with unit-norm and with unnormalised embeddings.
* L_DKD: the paper's D_SKL(p || q) = 1/2 (KL(p || q) + KL(q || p)) between per-sample softmax
  distributions over the embedding dimensions (the LwF lineage), logits e / (T s), s the spread
  of the teacher embedding (``temperature_scale: embedding``; ``none`` is the raw e / T, which
  is nearly uniform on unit vectors). ``reduction: mean`` over the batch (the paper writes a sum:
  ``sum``; the mean keeps the weight independent of the batch size, which grows 16 -> 256 within
  a step). ``kl`` and ``js`` are Table IV's variants.
* Knowledge fusion: after a step, retrieval uses concat(teacher(x), model(x)) (the previous and the
  new model); each half is used as is (InCloud evaluates raw Euclidean distances).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import torch
from torch import nn

from clpr.errors import ClprError
from clpr.losses.distillation import (
    DIVERGENCES,
    REDUCTIONS,
    SCALES,
    distribution_kd_loss,
    ranking_kd_loss,
)
from clpr.methods.base import Method, StepContext, relaxation, teacher_embedding
from clpr.registry import register


@register("methods", "kdf")
class KDF(Method):
    evaluation_only = frozenset({"fusion"})  # old (+) new at retrieval only: ``describe``

    @dataclass
    class Params:
        weight: float = 1.0  # lambda0 of the decaying distillation weight
        decay: bool = True
        tau: float = 0.01  # soft-rank temperature in units of tau_scale (measured: methods.md)
        tau_scale: str = "distance"  # distance (teacher batch's mean distance) | none
        exclude_query: bool = False  # True: soft ranks without j = q (earlier reading)
        temperature: float = 2.0  # L_DKD softmax temperature (in units of temperature_scale)
        temperature_scale: str = "embedding"  # embedding (teacher's spread) | none
        divergence: str = "skl"  # skl | kl | js (paper Table IV)
        reduction: str = "mean"  # mean | sum (the paper's sum over the batch)
        rkd: bool = True  # paper Table V switches
        dkd: bool = True
        fusion: bool = True

    def __init__(self, params: "KDF.Params") -> None:
        choices = {
            "divergence": DIVERGENCES,
            "reduction": REDUCTIONS,
            "temperature_scale": SCALES,
            "tau_scale": ("distance", "none"),
        }
        for key, valid in choices.items():
            if getattr(params, key) not in valid:
                raise ClprError(
                    f"method 'kdf': {key} must be {' or '.join(valid)}, "
                    f"got '{getattr(params, key)}'"
                )
        super().__init__(params)

    def trains_as(self) -> Optional[tuple[str, dict]]:
        # without L_RKD and L_DKD only the place loss on new data + memory is left: Base
        # (tests/test_methods.py: the same weights after every step); not for the variants
        # built on KDF (kdf-plus, kdf-compact, kdf-c), whose own terms or place loss remain
        if type(self) is KDF and not (self.params.rkd or self.params.dkd):
            return "finetune", {"replay": True}
        return None

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if ctx.teacher is None:
            return {}
        return self.distillation_terms(out, teacher_embedding(ctx, batch), ctx)

    def distillation_terms(self, out, old: torch.Tensor, ctx: StepContext) -> dict:
        """L_RKD and L_DKD against the teacher's embedding ``old`` of the same batch (variants
        that need ``old`` for terms of their own reuse the one teacher pass)."""
        p = self.params
        factor = p.weight * (relaxation(ctx.epoch, ctx.epochs) if p.decay else 1.0)
        terms = {}
        if p.rkd:
            terms["rkd"] = factor * ranking_kd_loss(
                out.embedding, old, p.tau, p.tau_scale, p.exclude_query
            )
        if p.dkd:
            terms["dkd"] = factor * distribution_kd_loss(
                out.embedding, old, p.temperature, p.divergence, p.reduction, p.temperature_scale
            )
        return terms

    def describe(
        self, model: nn.Module, teacher: Optional[nn.Module], clouds: torch.Tensor
    ) -> torch.Tensor:
        """old (+) new after step 1 (a pure function: the engine's evaluation reuses last step's
        descriptors for the old half, ``clpr.engine.descriptors``)."""
        new = model(clouds).embedding
        if not self.params.fusion or teacher is None:
            return new
        return torch.cat([teacher(clouds).embedding, new], dim=1)
