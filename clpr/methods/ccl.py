"""CCL (Cui et al., 2023): contrastive continual place recognition. The place-recognition loss is
the asymmetric contrastive loss with a momentum key encoder and a bank of key features
(``_contrastive.ContrastivePlace``); knowledge is kept by distilling the row-softmax distribution of
the batch similarities of the *memory* samples' projections, old vs new, weighted by the decaying
lambda(e) (lambda0 = 1, as CCL). Half of every batch's pairs come from the memory
(``memory_share`` 0.5: CCL draws 32 new + 32 memory samples per batch), so the KD, which needs two
memory pairs (with one the diagonal-masked row softmax is 1 for teacher and student alike), fires
on every batch."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import torch

from clpr.losses.contrastive import similarity_distribution_kd
from clpr.methods._contrastive import ContrastiveHooks, ContrastiveParams, ContrastivePlace
from clpr.methods.base import Method, StepContext, freeze_as_teacher, relaxation
from clpr.registry import register


@register("methods", "ccl")
class CCL(ContrastiveHooks, Method):
    memory_share = 0.5

    @dataclass
    class Params(ContrastiveParams):
        weight: float = 1.0  # lambda0 of the distribution distillation
        decay: bool = True
        kd_temperature: float = 0.1
        temperature: float = 0.07  # contrastive InfoNCE

        @property
        def place_temperature(self) -> float:
            return self.temperature

    def __init__(self, params: "CCL.Params") -> None:
        super().__init__(params)
        self.contrastive = ContrastivePlace(params)
        self.teacher_projector = None

    def before_step(self, ctx: StepContext) -> None:
        self.contrastive.begin_step(ctx)
        self.teacher_projector = None
        if ctx.teacher is not None:
            projector = copy.deepcopy(self.contrastive.projector)
            self.teacher_projector = freeze_as_teacher(projector, ctx.teacher_mode)

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        memory = batch.from_memory
        if ctx.teacher is None or memory is None or int(memory.sum()) < 2:
            return {}
        new = out.projection[memory]
        with torch.no_grad():
            # the whole batch, as the student sees it (batch statistics in teacher.mode train)
            old = self.teacher_projector(ctx.teacher(batch.clouds).embedding)[memory]
        factor = relaxation(ctx.epoch, ctx.epochs) if self.params.decay else 1.0
        kd = similarity_distribution_kd(new, old, self.params.kd_temperature)
        return {"distribution": self.params.weight * factor * kd}

    def state_dict(self) -> dict:
        teacher = self.teacher_projector
        return {
            "contrastive": self.contrastive.state_dict(),
            "teacher_projector": teacher.state_dict() if teacher is not None else None,
        }

    def load_state_dict(self, state: dict) -> None:
        self.contrastive.load_state_dict(state.get("contrastive", {}))
        if self.teacher_projector is not None and state.get("teacher_projector") is not None:
            self.teacher_projector.load_state_dict(state["teacher_projector"])
