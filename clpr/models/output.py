"""The one output contract of every backbone."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class ModelOutput:
    embedding: torch.Tensor  # (B, D) global descriptor; D is a property of the model, not 256
