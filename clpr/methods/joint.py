"""Joint training, the upper bound: every environment learnt at once with the place-recognition
loss (no memory, no distillation). It needs a one-step protocol that trains all environments
(``synth-joint`` or ``joint``); with a multi-step protocol it would just be fine-tuning."""

from dataclasses import dataclass

from clpr.errors import ClprError
from clpr.methods.base import Method, StepContext
from clpr.registry import register


@register("methods", "joint")
class Joint(Method):
    @dataclass
    class Params:
        pass

    def uses_memory(self) -> bool:
        return False

    def check_protocol(self, steps: int) -> None:
        if steps != 1:
            raise ClprError(
                f"method 'joint' needs a one-step protocol that trains every environment "
                f"(e.g. synth-joint or joint); this protocol has {steps} steps"
            )

    def before_step(self, ctx: StepContext) -> None:
        self.check_protocol(ctx.steps)
