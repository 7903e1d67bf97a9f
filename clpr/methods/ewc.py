"""Elastic Weight Consolidation (Kirkpatrick et al., 2017), rehearsal-free as in its paper.

After each step k the diagonal (empirical) Fisher of that step's own training data is estimated
at the weights that step ended with: F_k = mean over batches of (dL_PR / d theta)^2, one pass
(``fisher_batches: 0``) or the first N batches. The penalty keeps one quadratic term per past
step, as the original multi-task EWC: lambda sum_k sum_n F_k,n (theta_n - theta*_k,n)^2.

The Fisher of step k is computed when step k+1 begins, from the frozen teacher (exactly the model
step k ended with) on step k's data: the same numbers as at the end of step k, and it works when
step 1 is shared with another method's run (``initial_from``). It is never computed on the new
environment's data (InCloud's bug, anchors.md section 5) nor on the replay memory.
``replay: true`` additionally mixes the replay memory into the batches (the variant clpr ran
before; the KDF paper's EWC row, below its replay-only "Base", has no replay).
"""

from __future__ import annotations

import copy
import itertools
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
    @dataclass
    class Params:
        weight: float = 100.0
        replay: bool = False
        fisher_batches: int = 0  # batches of the past step's data per Fisher (0: one pass)

    def __init__(self, params: "EWC.Params") -> None:
        super().__init__(params)
        self.penalties: list[dict] = []  # one {"fisher", "anchor"} per past step

    def uses_memory(self) -> bool:
        return self.params.replay

    def before_step(self, ctx: StepContext) -> None:
        if ctx.teacher is None:
            self.penalties = []
            return
        batches = ctx.past_batches()
        if self.params.fisher_batches:
            batches = itertools.islice(batches, self.params.fisher_batches)
        fisher = diagonal_fisher(ctx.teacher, batches, ctx.place_loss)
        anchor = {n: p.detach().clone() for n, p in ctx.teacher.named_parameters()}
        self.penalties = self.penalties + [{"fisher": fisher, "anchor": anchor}]

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if not self.penalties:
            return {}
        total = sum(ewc_penalty(ctx.model, p["anchor"], p["fisher"]) for p in self.penalties)
        return {"ewc": self.params.weight * total}

    def state_dict(self) -> dict:
        return {"penalties": list(self.penalties)}

    def load_state_dict(self, state: dict) -> None:
        self.penalties = list(state.get("penalties") or [])
