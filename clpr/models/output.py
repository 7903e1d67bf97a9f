"""The one output contract of every backbone."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import torch


@dataclass
class ModelOutput:
    embedding: torch.Tensor  # (B, D) global descriptor; D is a property of the model, not 256
    # a method's projection of the batch made by its own place loss (``stats["projection"]``),
    # handed by the engine to the method's loss terms; None otherwise
    projection: Optional[torch.Tensor] = None
