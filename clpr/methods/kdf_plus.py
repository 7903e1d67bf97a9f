"""KDF+ as far as it is published (Wang et al. 2025, "Learning from Mistakes: Loss-Aware Memory
Enhanced Continual Learning for LiDAR Place Recognition", arXiv 2511.15597; abstract only, no
code): KDF with *rehearsal enhancement*, a term asking every replayed pair's place loss to fall
slightly below its loss under the previous step's model (``clpr.losses.rehearsal``). Its other
half, loss-aware sampling of the memory, is a memory policy usable with every method:
``memory.policy: loss_aware`` (the ``kdf+`` rows of sweeps/beyond-kdf-synth.yaml set both).

The teacher's embedding of the batch, which KDF computes anyway, gives the previous step's loss,
so the term costs no extra pass. It does not decay with KDF's lambda(e): the replayed places are
to keep improving through the whole step.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clpr.losses.rehearsal import rehearsal_loss
from clpr.methods.base import StepContext, teacher_embedding
from clpr.methods.kdf import KDF
from clpr.registry import register


@register("methods", "kdf-plus")
class KDFPlus(KDF):
    @dataclass
    class Params(KDF.Params):
        rehearsal: bool = True
        rehearsal_weight: float = 1.0
        rehearsal_decrease: float = 0.1  # share below the previous step's loss asked for

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if ctx.teacher is None:
            return {}
        old = teacher_embedding(ctx, batch)
        terms = self.distillation_terms(out, old, ctx)
        p = self.params
        if p.rehearsal and batch.from_memory is not None:
            margin = getattr(ctx.place_loss, "margin", 0.2)
            terms["rehearsal"] = p.rehearsal_weight * rehearsal_loss(
                out.embedding,
                old,
                batch.positives,
                batch.negatives,
                batch.from_memory,
                margin,
                decrease=p.rehearsal_decrease,
            )
        return terms
