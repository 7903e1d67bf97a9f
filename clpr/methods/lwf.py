"""Learning without Forgetting as InCloud implements it for place recognition: KL divergence
between the temperature-softened softmax over the *embedding dimensions* of the old and the new
model, on the same (new + memory) batch; no decay."""

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from clpr.methods.base import Method, StepContext, teacher_embedding
from clpr.registry import register


def lwf_loss(new: torch.Tensor, old: torch.Tensor, temperature: float) -> torch.Tensor:
    """KL(softmax(old / T) || softmax(new / T)), mean over the batch (``batchmean``)."""
    log_p_new = F.log_softmax(new / temperature, dim=1)
    q_old = F.softmax(old / temperature, dim=1)
    return F.kl_div(log_p_new, q_old, reduction="batchmean")


@register("methods", "lwf")
class LwF(Method):
    @dataclass
    class Params:
        weight: float = 1.0
        temperature: float = 2.0

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if ctx.teacher is None:
            return {}
        old = teacher_embedding(ctx, batch)
        return {"lwf": self.params.weight * lwf_loss(out.embedding, old, self.params.temperature)}
