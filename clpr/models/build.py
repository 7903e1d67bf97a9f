"""Build a backbone by registered name from plain keyword parameters (validated)."""

from __future__ import annotations

import dataclasses

from torch import nn

from clpr import registry
from clpr.errors import ClprError


def build_backbone(name: str, **params) -> nn.Module:
    """``registry['backbones'][name]`` is a Params dataclass with a ``build()`` method."""
    params_cls = registry.get("backbones", name)
    valid = {f.name for f in dataclasses.fields(params_cls)}
    unknown = sorted(set(params) - valid)
    if unknown:
        raise ClprError(
            f"backbone '{name}': unknown parameter(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(valid))}"
        )
    return params_cls(**params).build()


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
