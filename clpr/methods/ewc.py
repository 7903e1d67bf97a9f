"""Elastic Weight Consolidation with the Fisher information of the PAST environments.

Before each step after the first, the diagonal (empirical) Fisher is estimated on the replay
memory — the only data of past environments clpr keeps — at the previous weights:
F_n = mean over memory batches of (dL_PR / d theta_n)^2; the penalty is
lambda * sum_n F_n (theta_n - theta*_n)^2. InCloud computes it on the *new* environment's data
(anchors.md section 5), which measures importance for the wrong task.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import torch

from clpr.methods.base import Method, StepContext
from clpr.registry import register


def diagonal_fisher(model: torch.nn.Module, batches, place_loss) -> dict[str, torch.Tensor]:
    """Mean squared gradient of the place-recognition loss per parameter, on a private copy of
    the model (train-mode BN statistics of the copy are discarded, the real model is untouched)."""
    work = copy.deepcopy(model).train().requires_grad_(True)
    params = dict(work.named_parameters())
    fisher = {n: torch.zeros_like(p) for n, p in params.items()}
    count = 0
    for batch in batches:
        work.zero_grad(set_to_none=True)
        loss, _ = place_loss(work(batch.clouds).embedding, batch.positives, batch.negatives)
        loss.backward()
        for n, p in params.items():
            if p.grad is not None:
                fisher[n] += p.grad.detach() ** 2
        count += 1
    return {n: f / max(count, 1) for n, f in fisher.items()}


def ewc_penalty(model: torch.nn.Module, anchor: dict, fisher: dict) -> torch.Tensor:
    terms = [
        (fisher[n] * (p - anchor[n]) ** 2).sum() for n, p in model.named_parameters() if n in fisher
    ]
    return torch.stack(terms).sum()


@register("methods", "ewc")
class EWC(Method):
    requires_memory = True

    @dataclass
    class Params:
        weight: float = 100.0

    def __init__(self, params: "EWC.Params") -> None:
        super().__init__(params)
        self.fisher: dict | None = None
        self.anchor: dict | None = None

    def before_step(self, ctx: StepContext) -> None:
        self.fisher = self.anchor = None
        if ctx.teacher is None or ctx.memory_batches is None:
            return
        self.fisher = diagonal_fisher(ctx.teacher, ctx.memory_batches(), ctx.place_loss)
        self.anchor = {n: p.detach().clone() for n, p in ctx.teacher.named_parameters()}

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if self.fisher is None:
            return {}
        return {"ewc": self.params.weight * ewc_penalty(ctx.model, self.anchor, self.fisher)}

    def state_dict(self) -> dict:
        return {"fisher": self.fisher, "anchor": self.anchor}

    def load_state_dict(self, state: dict) -> None:
        self.fisher, self.anchor = state.get("fisher"), state.get("anchor")
