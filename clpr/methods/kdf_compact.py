"""KDF with fusion at a constant descriptor size (beyond the paper).

KDF retrieves with old (+) new: a descriptor twice the backbone's width, two backbone passes per
scan, and after every step the deployed map re-described by both models. ``kdf-compact`` trains
each step as KDF does, then runs ``consolidation_epochs`` more epochs on the same data (the new
environment and the replay memory) in which the model is taught the fused descriptor: the target
is concat(teacher(x), frozen(x)), ``frozen`` the model as the step's own epochs left it (the
model full fusion would pair with the teacher), through a soft-rank L_RKD and a relational
distance term (``clpr.losses.fusion``); the place loss stays on. Retrieval then uses the model
alone: the backbone's width, one pass per scan. The next step's teacher is this consolidated
model, so what fusion kept is carried forward.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Optional

import torch
from torch import nn

from clpr.losses.distillation import ranking_kd_loss
from clpr.losses.fusion import fused_target, relational_distance_loss
from clpr.methods.base import StepContext, freeze_as_teacher, teacher_embedding
from clpr.methods.kdf import KDF
from clpr.registry import register


@register("methods", "kdf-compact")
class KDFCompact(KDF):
    @dataclass
    class Params(KDF.Params):
        fusion: bool = False  # retrieval with the model alone (the point of this variant)
        consolidation: int = 1  # epochs after each step's own
        # x10: at weight 1 the two terms start at 0.02 and 0.006 beside a place loss of 0.4-0.6
        # (tiny benchmark), too weak to move the model in one epoch; docs/methods.md
        fusion_rank_weight: float = 10.0
        fusion_distance_weight: float = 10.0

    def __init__(self, params: "KDFCompact.Params") -> None:
        super().__init__(params)
        self._frozen: Optional[nn.Module] = None  # the step's model before consolidation
        self._frozen_state: Optional[dict] = None  # from a checkpoint, loaded on first use
        self._frozen_step = -1

    def consolidation_epochs(self, step: int) -> int:
        return self.params.consolidation

    def before_step(self, ctx: StepContext) -> None:
        if self._frozen_step != ctx.step:  # a resumed step keeps the checkpoint's snapshot
            self._frozen, self._frozen_state = None, None

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if ctx.teacher is None:
            return {}
        if not ctx.consolidating:
            return super().loss_terms(batch, out, ctx)
        frozen = self._frozen_model(ctx)
        with torch.no_grad():
            target = fused_target(teacher_embedding(ctx, batch), frozen(batch.clouds).embedding)
        p = self.params
        return {
            "fusion_rank": p.fusion_rank_weight
            * ranking_kd_loss(out.embedding, target, p.tau, p.tau_scale, p.exclude_query),
            "fusion_distance": p.fusion_distance_weight
            * relational_distance_loss(out.embedding, target),
        }

    def _frozen_model(self, ctx: StepContext) -> nn.Module:
        if self._frozen is None:
            self._frozen = copy.deepcopy(ctx.model)  # the weights the step's own epochs left
            if self._frozen_state is not None and self._frozen_step == ctx.step:
                self._frozen.load_state_dict(self._frozen_state)  # resumed in consolidation
            freeze_as_teacher(self._frozen, "eval")
            self._frozen_state, self._frozen_step = None, ctx.step
        return self._frozen

    def state_dict(self) -> dict:
        frozen = self._frozen.state_dict() if self._frozen is not None else self._frozen_state
        return {"frozen": frozen, "frozen_step": self._frozen_step}

    def load_state_dict(self, state: dict) -> None:
        self._frozen, self._frozen_state = None, state.get("frozen")
        self._frozen_step = state.get("frozen_step", -1)
