"""Build a backbone by registered name from plain keyword parameters (validated)."""

from __future__ import annotations

from torch import nn

from clpr import registry


def build_backbone(name: str, **params) -> nn.Module:
    """``registry['backbones'][name]`` is a Params dataclass with a ``build()`` method."""
    params_cls = registry.get("backbones", name)
    return registry.validated_params(f"backbone '{name}'", params_cls, params).build()


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
