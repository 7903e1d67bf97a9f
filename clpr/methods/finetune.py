"""Fine-tuning: each new environment is learnt with the place-recognition loss alone (the
forgetting baseline; with ``memory.pairs > 0`` it is replay-only)."""

from dataclasses import dataclass

from clpr.methods.base import Method
from clpr.registry import register


@register("methods", "finetune")
class FineTune(Method):
    @dataclass
    class Params:
        pass
