"""Mixed precision of a backbone's forward pass (``precision: fp32 | bf16 | auto``).

A backbone's ``forward`` is decorated with ``autocast_forward``; the engine sets the root
module's ``compute_dtype`` (``set_precision``). Under bf16 the backbone's matmuls and
convolutions run in bf16 (sparse convolutions accumulate in fp32, ``clpr.models.sparse.conv``;
NetVLAD's residual aggregation runs in fp32, ``clpr.models.heads``) and the embedding comes out
in fp32, so every loss term, distance, soft rank and the optimizer state stay fp32. The
attribute is not a parameter or buffer: checkpoints are unchanged, and a teacher copied from the
model describes in the same precision.
"""

from __future__ import annotations

import functools

import torch
from torch import nn

from clpr.errors import ClprError
from clpr.models.output import ModelOutput

PRECISIONS = ("fp32", "bf16", "auto")


def native_bf16(device: torch.device) -> bool:
    """Whether bf16 matmuls run natively: AVX512-BF16 or AMX on a CPU, bf16 support on a GPU."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    if device.type == "cpu":
        return torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported()
    return False


def resolve_precision(name: str, device: torch.device) -> torch.dtype | None:
    """``None`` for fp32 (autocast off), ``torch.bfloat16`` for bf16."""
    if name not in PRECISIONS:
        raise ClprError(f"config key 'precision': must be {', '.join(PRECISIONS)}; got '{name}'")
    if name == "bf16" or (name == "auto" and native_bf16(device)):
        return torch.bfloat16
    return None


def set_precision(model: nn.Module, dtype: torch.dtype | None) -> nn.Module:
    model.compute_dtype = dtype
    return model


def precision_name(model: nn.Module) -> str:
    """What ``model`` computes in, ``bf16`` or ``fp32`` (``auto`` resolved on this machine)."""
    return "bf16" if getattr(model, "compute_dtype", None) is torch.bfloat16 else "fp32"


def autocast_forward(forward):
    """Decorator of a backbone's ``forward(self, clouds) -> ModelOutput``."""

    @functools.wraps(forward)
    def wrapped(self, clouds: torch.Tensor) -> ModelOutput:
        dtype = getattr(self, "compute_dtype", None)
        if dtype is None:
            return forward(self, clouds)
        with torch.autocast(clouds.device.type, dtype=dtype):
            out = forward(self, clouds)
        return ModelOutput(out.embedding.float())

    wrapped.autocast = True  # tests check that every backbone has it
    return wrapped
