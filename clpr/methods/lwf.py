"""Learning without Forgetting as InCloud implements it for place recognition: KL divergence
between the temperature-softened softmax over the *embedding dimensions* of the old and the new
model on the same batch; no decay.

Rehearsal-free like its paper (``replay: false``, the default): the batches hold new data only
(the KDF paper's LwF row is below its own replay-only "Base", which it could hardly be with
replay). ``replay: true`` mixes the replay memory in, as clpr did before.

The temperature is measured in units of the teacher embedding's spread
(``temperature_scale: embedding``, see ``clpr.losses.distillation``): InCloud's raw softmax(e / 2)
(``none``) is nearly uniform on unit-norm embeddings (LoGG3D-Net), where the term vanishes.
"""

from dataclasses import dataclass

import torch

from clpr.errors import ClprError
from clpr.losses.distillation import SCALES, dimension_distributions, divergence_rows
from clpr.methods.base import Method, StepContext, teacher_embedding
from clpr.registry import register


def lwf_loss(
    new: torch.Tensor, old: torch.Tensor, temperature: float, scale: str = "none"
) -> torch.Tensor:
    """KL(softmax(old / T') || softmax(new / T')), mean over the batch (``batchmean``); T' = T
    (``scale="none"``) or T times the teacher embedding's spread (``"embedding"``)."""
    log_p, log_q = dimension_distributions(new, old.detach(), temperature, scale)
    return divergence_rows(log_p, log_q, "kl").mean()


@register("methods", "lwf")
class LwF(Method):
    @dataclass
    class Params:
        weight: float = 1.0
        temperature: float = 2.0
        temperature_scale: str = "embedding"  # embedding | none (InCloud's raw e / T)
        replay: bool = False

    def __init__(self, params: "LwF.Params") -> None:
        if params.temperature_scale not in SCALES:
            raise ClprError(
                f"method 'lwf': temperature_scale must be {' or '.join(SCALES)}, "
                f"got '{params.temperature_scale}'"
            )
        super().__init__(params)

    def uses_memory(self) -> bool:
        return self.params.replay

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        if ctx.teacher is None:
            return {}
        old = teacher_embedding(ctx, batch)
        p = self.params
        return {"lwf": p.weight * lwf_loss(out.embedding, old, p.temperature, p.temperature_scale)}
