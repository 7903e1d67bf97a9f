"""The method interface: a few hooks the engine calls by name; methods never step the optimizer.

* ``uses_memory()`` — whether the replay memory is mixed into this method's batches, and
  ``memory_share`` — the share of each batch's pairs drawn from it (None: memory items are
  ordinary items of the step's data, InCloud's rule; ``memory.share`` in the config overrides);
* ``before_step(ctx)`` — once before training a protocol step (e.g. snapshot parameters, build a
  projector); ``trainable_modules()`` — modules besides the backbone that the optimizer updates;
* ``place_loss(batch, out, ctx)`` — a method's own place-recognition loss, (loss, stats with
  ``non_zero_share`` and, optionally, ``projection``: the batch's projections, which the engine
  hands to ``loss_terms`` as ``out.projection``); ``None`` (the default): the triplet loss;
* ``loss_terms(batch, out, ctx)`` — named extra loss terms for one batch (the engine adds the
  place-recognition loss, sums, and does the only backward/step);
* ``after_update(ctx)`` — after each optimizer step (e.g. a momentum encoder's update);
* ``consolidation_epochs(step)`` — epochs the engine runs after a step's own (0 by default; the
  context's ``epoch`` then counts on past ``epochs``, ``ctx.consolidating`` is true);
* ``describe(model, teacher, clouds)`` — the retrieval descriptor (fusion methods override it);
* ``state_dict()`` / ``load_state_dict()`` — for checkpoints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterable, Optional

import torch
from torch import nn

from clpr import registry


@dataclass(frozen=True)
class StepContext:
    """Read-only view of the engine's state handed to the hooks."""

    step: int  # 0-based protocol step
    envs: tuple[str, ...]  # environments trained at this step
    model: nn.Module
    teacher: Optional[nn.Module]  # frozen copy of the previous step's model (teacher_mode)
    device: torch.device
    epoch: int = 0  # 0-based, for loss_terms
    epochs: int = 1
    # Batches of the replay memory (past environments only, before this step's update), and the
    # place-recognition loss ``(embedding, positives, negatives) -> (loss, stats)``.
    memory_batches: Optional[Callable[[], Iterable[Any]]] = None
    place_loss: Optional[Callable] = None
    data: Any = None  # the step's mixed TrainingSet (batch ids index it)
    steps: int = 1  # number of steps of the protocol
    # Batches (no augmentation, no memory) of the environments the previous step trained: that
    # step's own data, e.g. for EWC's Fisher at the weights it ended with.
    past_batches: Optional[Callable[[], Iterable[Any]]] = None
    # "eval" (clpr's default: running BN statistics) or "train" (InCloud / CCL / MICL's code:
    # batch statistics, running statistics left unchanged); see ``freeze_as_teacher``.
    teacher_mode: str = "eval"
    # a few of the step's own clouds on the device, for a hook that must probe the backbone
    # (e.g. the width of its descriptor)
    sample: Optional[torch.Tensor] = None

    @property
    def consolidating(self) -> bool:
        """In the epochs a method asked for after the step's own (``consolidation_epochs``)."""
        return self.epoch >= self.epochs


class Method:
    # Which place-recognition loss step 1 trains with: runs may share a step 1 (``initial_from``)
    # only within one kind.
    place_kind = "triplet"
    # The share of every batch's pairs drawn from the replay memory (None: memory items are
    # ordinary items). Methods whose terms live on that share (CCL's KD, MICL's seen and
    # current-past terms) set it and refuse to run without a memory.
    memory_share: Optional[float] = None
    place_loss: Optional[Callable] = None  # or a method (batch, out, ctx) -> (loss, stats)
    # Parameters that change only the retrieval descriptor, not training (KDF's fusion): a run
    # differing from another only in them can take its steps (``steps_from``).
    evaluation_only: frozenset = frozenset()

    @dataclass
    class Params:
        pass

    def __init__(self, params: Any) -> None:
        self.params = params

    def uses_memory(self) -> bool:
        return True

    def trains_as(self) -> Optional[tuple[str, dict]]:
        """Another method (name, parameters) that trains exactly what this one does, so a run
        of it can take that method's steps (``steps_from``); None: only itself."""
        return None

    def check_protocol(self, steps: int) -> None:
        """Refuse (ClprError) a protocol this method cannot run, before anything is written."""
        return None

    def before_step(self, ctx: StepContext) -> None:
        return None

    def trainable_modules(self) -> list[nn.Module]:
        return []

    def after_update(self, ctx: StepContext) -> None:
        return None

    def consolidation_epochs(self, step: int) -> int:
        return 0

    def loss_terms(self, batch, out, ctx: StepContext) -> dict[str, torch.Tensor]:
        return {}

    def describe(
        self, model: nn.Module, teacher: Optional[nn.Module], clouds: torch.Tensor
    ) -> torch.Tensor:
        return model(clouds).embedding

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        return None


def build_method(name: str, params: dict) -> Method:
    cls = registry.get("methods", name)
    return cls(registry.validated_params(f"method '{name}'", cls.Params, params))


def relaxation(epoch: int, epochs: int, gamma: float = 10.0) -> float:
    """Distillation weight factor lambda(e) / lambda0 = 1 / (1 + exp(gamma (l_e - 0.5))) with
    l = linspace(0, 1, E) as InCloud computes it (0-based epoch e): ~1 at the start, 1/2 at mid
    training, ~0 at the end (paper-notes 1: the paper's typeset formula is a typo of this)."""
    import math

    position = epoch / (epochs - 1) if epochs > 1 else 0.0
    return 1.0 / (1.0 + math.exp(gamma * (position - 0.5)))


def teacher_embedding(ctx: StepContext, batch) -> torch.Tensor:
    """The frozen previous model's embedding of the batch (no gradient, eval mode)."""
    with torch.no_grad():
        return ctx.teacher(batch.clouds).embedding


def freeze_as_teacher(module: nn.Module, mode: str = "eval") -> nn.Module:
    """Frozen (no gradient) in ``mode``. ``train``: batch norm normalises with the batch's own
    statistics, as the baselines' code runs its teacher (never put in eval), but its running
    statistics stay those of the trained model (momentum 0), so evaluation is unaffected."""
    module.requires_grad_(False)
    if mode == "eval":
        return module.eval()
    module.train()
    for m in module.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            m.momentum = 0.0
    return module
