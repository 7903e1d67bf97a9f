"""MICL (Liu et al., 2024): mutual-information-based continual place recognition.

On the projections z (L2-normalised, tau = 0.07) of a mixed new + memory batch, three InfoNCE
terms with the mean over positives (``losses.contrastive.mutual_info_loss``):
* L_new — new model, new-environment elements among themselves;
* L_seen — new model, memory elements among themselves;
* L_cp — anchors from the new model on memory, positives/negatives from the *old* model on memory.
Total L_PR + w (L_new + L_seen + L_cp); MICL's code ignores its weight (w = 1). ``place: triplet``
is MICL-T (the triplet loss on the mixed batch stands for its L_trip(new) + L_trip(memory));
``place: contrastive`` is MICL-C (CCL's contrastive loss, whose projector the MI terms share).
MICL's optional uncertainty weighting is not implemented (its code notes bugs with it).

Batches hold as many memory pairs as new ones (``memory_share`` 0.5: MICL draws 72 new + 72
memory pairs per batch), so L_seen and L_cp have in-memory negatives in every batch.

The MICL-T projector: MICL's model carries it from the step-0 checkpoint, never trained there
but run in every train-mode forward pass, so its batch-norm statistics are those of the previous
model's embeddings; old and new models load the same one. clpr creates it at the first continual
step (step 1 stays the same as every triplet method's), sets its running statistics from the
teacher's embeddings of the previous step's data (``calibrate_batch_norm``), and the teacher's
copy is frozen like the teacher: at the first batch old and new projections then agree (exactly
with ``teacher.mode: train``, up to the batch-vs-population statistics with ``eval``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import torch

from clpr.errors import ClprError
from clpr.losses.contrastive import mutual_info_loss
from clpr.methods._contrastive import (
    ContrastiveHooks,
    ContrastiveParams,
    ContrastivePlace,
    LazyProjector,
)
from clpr.methods.base import Method, StepContext, freeze_as_teacher
from clpr.registry import register


@register("methods", "micl")
class MICL(ContrastiveHooks, Method):
    memory_share = 0.5

    @dataclass
    class Params(ContrastiveParams):  # projection_dim: also MICL-T's own head
        place: str = "triplet"  # triplet (MICL-T) | contrastive (MICL-C)
        weight: float = 1.0
        temperature: float = 0.07  # the MI terms' InfoNCE
        temperature_contrastive: float = 0.07  # contrastive place loss only (CCL's)

        @property
        def place_temperature(self) -> float:
            return self.temperature_contrastive

    def __init__(self, params: "MICL.Params") -> None:
        if params.place not in ("triplet", "contrastive"):
            raise ClprError(
                f"method 'micl': place must be triplet or contrastive, got '{params.place}'"
            )
        super().__init__(params)
        self.contrastive = None
        if params.place == "contrastive":
            self.contrastive = ContrastivePlace(params)
        # MICL-T's own projection head; MICL-C's MI terms share the contrastive one
        self.head = (
            self.contrastive.head if self.contrastive else LazyProjector(params.projection_dim)
        )
        self.teacher_projector = None

    def before_step(self, ctx: StepContext) -> None:
        if self.contrastive is not None:
            self.contrastive.begin_step(ctx)
        elif ctx.teacher is not None and self.head.build(ctx.model, ctx.sample):
            if ctx.past_batches is not None:  # a new head: statistics of the old embeddings
                calibrate_batch_norm(self.head.module, ctx.teacher, ctx.past_batches())
        self.teacher_projector = None
        if ctx.teacher is not None:
            projector = copy.deepcopy(self.head.module)
            self.teacher_projector = freeze_as_teacher(projector, ctx.teacher_mode)

    def trainable_modules(self):
        return [self.head.module] if self.head.module is not None else []

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        memory = batch.from_memory
        if ctx.teacher is None or memory is None:
            return {}
        z = out.projection if self.contrastive else self.head.module(out.embedding)
        tau, new = self.params.temperature, ~memory
        pos, neg = batch.positives, batch.negatives

        def within(mask):
            return pos[mask][:, mask], neg[mask][:, mask]

        terms = {"mi_new": mutual_info_loss(z[new], z[new], *within(new), tau)}
        if int(memory.sum()) >= 2:
            with torch.no_grad():
                # the whole batch, as the student sees it (batch statistics in teacher.mode train)
                old = self.teacher_projector(ctx.teacher(batch.clouds).embedding)[memory]
            terms["mi_seen"] = mutual_info_loss(z[memory], z[memory], *within(memory), tau)
            terms["mi_cp"] = mutual_info_loss(z[memory], old, *within(memory), tau)
        return {k: self.params.weight * v for k, v in terms.items()}

    def state_dict(self) -> dict:
        teacher = self.teacher_projector
        out = {"teacher_projector": teacher.state_dict() if teacher is not None else None}
        if self.contrastive is not None:
            return {**out, "contrastive": self.contrastive.state_dict()}
        return {**out, "projector": self.head.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        if self.contrastive is not None:
            self.contrastive.load_state_dict(state.get("contrastive", {}))
        else:
            self.head.load_state_dict(state.get("projector"))
        if self.teacher_projector is not None and state.get("teacher_projector") is not None:
            self.teacher_projector.load_state_dict(state["teacher_projector"])


def calibrate_batch_norm(projector: torch.nn.Module, teacher, batches, limit: int = 32) -> None:
    """Set the projector's batch-norm running statistics to the population statistics of the
    teacher's embeddings over (up to ``limit``) batches, as MICL's checkpointed projector has
    them from the previous step's forward passes. Weights are untouched."""
    norms = [m for m in projector.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    saved = [m.momentum for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average over the calibration batches
    was_training = projector.training
    projector.train()
    with torch.no_grad():
        for k, batch in enumerate(batches):
            if k == limit:
                break
            projector(teacher(batch.clouds).embedding)
    for m, momentum in zip(norms, saved):
        m.momentum = momentum
    projector.train(was_training)
