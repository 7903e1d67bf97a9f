"""Fine-tuning: each new environment is learnt with the place-recognition loss alone, without
replay (the paper's forgetting baseline). ``replay: true`` gives the paper's ablation "Base":
the place-recognition loss on new data mixed with the replay memory."""

from dataclasses import dataclass

from clpr.methods.base import Method
from clpr.registry import register


@register("methods", "finetune")
class FineTune(Method):
    @dataclass
    class Params:
        replay: bool = False

    def uses_memory(self) -> bool:
        return self.params.replay
