"""Training guards: a non-finite loss term or weight stops training with a message naming the
step, epoch and term; the last good checkpoint is left untouched."""

from __future__ import annotations

import math

import torch

from clpr.errors import ClprError
from clpr.run import RunFolder


def check_terms(terms: dict, step: int, epoch: int, folder: RunFolder) -> None:
    for name, value in terms.items():
        v = float(value.detach())
        if not math.isfinite(v):
            raise ClprError(
                f"step {step + 1}, epoch {epoch + 1}: loss term '{name}' is {v}; training "
                f"stopped, the last good checkpoint is kept in {folder.last_path.parent} "
                f"(clpr train --resume {folder} after fixing the cause)"
            )


def check_weights(model: torch.nn.Module, step: int, epoch: int, folder: RunFolder) -> None:
    for name, p in model.named_parameters():
        if not torch.isfinite(p).all():
            raise ClprError(
                f"step {step + 1}, epoch {epoch + 1}: weight '{name}' is not finite; training "
                f"stopped, the last good checkpoint is kept in {folder.last_path.parent}"
            )
