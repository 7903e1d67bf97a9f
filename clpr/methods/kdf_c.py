"""KDF-C, the paper's contrastive variant ("Ours-C"): KDF's ranking and distribution distillation
and knowledge fusion, with CCL's asymmetric contrastive place-recognition loss instead of the
triplet loss (paper-notes 12)."""

from __future__ import annotations

from dataclasses import dataclass

from clpr.methods._contrastive import ContrastiveHooks, ContrastiveParams, ContrastivePlace
from clpr.methods.base import StepContext
from clpr.methods.kdf import KDF
from clpr.registry import register


@register("methods", "kdf-c")
class KDFContrastive(ContrastiveHooks, KDF):
    @dataclass
    class Params(KDF.Params, ContrastiveParams):
        temperature_contrastive: float = 0.07

        @property
        def place_temperature(self) -> float:
            return self.temperature_contrastive

    def __init__(self, params: "KDFContrastive.Params") -> None:
        super().__init__(params)
        self.contrastive = ContrastivePlace(params)

    def before_step(self, ctx: StepContext) -> None:
        super().before_step(ctx)
        self.contrastive.begin_step(ctx)

    def state_dict(self) -> dict:
        return {"contrastive": self.contrastive.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.contrastive.load_state_dict(state.get("contrastive", {}))
