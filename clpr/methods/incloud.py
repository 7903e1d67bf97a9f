"""InCloud (Knights et al., IROS 2022): angle-wise structure-aware distillation (RKD angle loss)
between the old and new embedding spaces, weighted by the decaying lambda(e) (lambda0 = 110 as
InCloud's 4-step script)."""

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from clpr.methods.base import Method, StepContext, relaxation, teacher_embedding
from clpr.registry import register


def angles(emb: torch.Tensor) -> torch.Tensor:
    """A[i, j, k] = <u_ij, u_ik>, u_ij the unit vector from e_i to e_j (zero when i == j)."""
    diff = emb[None, :, :] - emb[:, None, :]  # (B, B, D): e_j - e_i
    unit = F.normalize(diff, p=2, dim=2)  # zero vectors stay zero
    return unit @ unit.transpose(1, 2)  # (B, B, B)


def structure_aware_loss(new: torch.Tensor, old: torch.Tensor, slack: float = 2e-4) -> torch.Tensor:
    """Mean over the positive terms of relu(SmoothL1(A_new, A_old) - slack) (over all terms when
    none is positive), as InCloud's StructureAware."""
    with torch.no_grad():
        target = angles(old)
    terms = torch.relu(F.smooth_l1_loss(angles(new), target, reduction="none", beta=1.0) - slack)
    positive = terms > 0
    return terms[positive].mean() if positive.any() else terms.mean()


@register("methods", "incloud")
class InCloud(Method):
    @dataclass
    class Params:
        weight: float = 110.0  # lambda0
        decay: bool = True  # InCloud's adjust_weight

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if ctx.teacher is None:
            return {}
        factor = relaxation(ctx.epoch, ctx.epochs) if self.params.decay else 1.0
        old = teacher_embedding(ctx, batch)
        return {"structure": self.params.weight * factor * structure_aware_loss(out.embedding, old)}
