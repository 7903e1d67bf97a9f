"""The CCL contrastive place-recognition loss as a component that methods own (``ccl``, ``kdf-c``,
``micl`` with ``place: contrastive``): a projector, a momentum key encoder and a bank of key
features indexed by the step's dataset elements. Not a method itself (no ``register``).

Choices, and why:
* The key encoder is a momentum copy (m = 0.99) of backbone + projector, re-initialised from the
  query encoder at the start of each step (CCL builds it per step), kept in train mode as MoCo.
* The bank is filled lazily with each batch's keys *before* negatives are drawn, so in-batch
  true negatives are candidates from the first batch on (CCL pre-fills it with one extra pass).
* The retrieval descriptor stays the backbone embedding (CCL trains only z but evaluates x;
  here gradients of z flow through the backbone, so x is trained too).
* The batch size stays fixed (``non_zero_share`` reported as 1): CCL uses fixed batches, and the
  triplet expansion rule has no meaning for this loss.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch
from torch import nn

from clpr.losses.contrastive import Projector, asymmetric_contrastive_loss
from clpr.methods.base import StepContext
from clpr.models.describe import eval_mode


@dataclass
class ContrastiveParams:
    """The contrastive place loss's parameters, one type for every method that trains with it
    (``ccl``, ``micl`` with ``place: contrastive``, ``kdf-c``: their ``Params`` derive from it).
    Its InfoNCE temperature is ``place_temperature``: CCL calls it ``temperature``; MICL and
    KDF-C, whose ``temperature`` belongs to another term, ``temperature_contrastive``."""

    projection_dim: int = 128
    momentum: float = 0.99
    num_negatives: int = 1000

    @property
    def place_temperature(self) -> float:
        raise NotImplementedError


def embedding_dim(model: nn.Module, clouds: torch.Tensor) -> int:
    """D of a backbone, from one forward pass on ``clouds`` (a few of the step's own: the
    contract fixes only the shape (B, D), not where D is stored, nor the points per cloud)."""
    with eval_mode(model), torch.no_grad():
        return int(model(clouds).embedding.shape[1])


def partners(positives: torch.Tensor) -> torch.Tensor:
    """For each batch element, the batch index of one positive (the sampler's pair partner is the
    first positive of a pair layout [a0, p0, a1, p1, ...]); elements without one get themselves."""
    has = positives.any(1)
    first = positives.float().argmax(1)
    own = torch.arange(len(positives), device=positives.device)
    return torch.where(has, first, own)


class LazyProjector:
    """A projection head built on first use (its input width is the backbone's D, known only
    from a forward pass) that a checkpoint can restore before it exists."""

    def __init__(self, out_dim: int) -> None:
        self.out_dim = out_dim
        self.module: Optional[Projector] = None
        self._pending: Optional[dict] = None

    def build(self, model: nn.Module, sample: torch.Tensor) -> bool:
        """Create it if needed (on ``sample``'s device, its width from the backbone's output on
        ``sample``); True when it is new and was not restored (fresh weights)."""
        if self.module is not None:
            return False
        self.module = Projector(embedding_dim(model, sample), self.out_dim).to(sample.device)
        if self._pending is not None:
            self.module.load_state_dict(self._pending)
            self._pending = None
            return False
        return True

    def state_dict(self) -> Optional[dict]:
        # not built yet: the restored weights it will be built with (a run that started from
        # another run's step 1 checkpoints its step boundary before step 2 builds the head)
        return self.module.state_dict() if self.module is not None else self._pending

    def load_state_dict(self, state: Optional[dict]) -> None:
        if state is None:
            return
        if self.module is None:
            self._pending = state
        else:
            self.module.load_state_dict(state)


class ContrastivePlace:
    def __init__(self, params: ContrastiveParams) -> None:
        self.projection_dim, self.momentum = params.projection_dim, params.momentum
        self.temperature, self.num_negatives = params.place_temperature, params.num_negatives
        self.head = LazyProjector(params.projection_dim)
        self.key_model: Optional[nn.Module] = None
        self.key_projector: Optional[Projector] = None
        self.bank: Optional[torch.Tensor] = None
        self.filled: Optional[torch.Tensor] = None

    @property
    def projector(self) -> Optional[Projector]:
        return self.head.module

    def begin_step(self, ctx: StepContext) -> None:
        self.head.build(ctx.model, ctx.sample)
        self.query_model = ctx.model
        self.key_model = copy.deepcopy(ctx.model).requires_grad_(False)
        self.key_projector = copy.deepcopy(self.projector).requires_grad_(False)
        self.data = ctx.data
        self.bank = torch.zeros(len(ctx.data), self.projection_dim, device=ctx.device)
        self.filled = torch.zeros(len(ctx.data), dtype=torch.bool, device=ctx.device)

    def loss(self, batch, out, ctx: StepContext):
        """(loss, stats); ``stats["projection"]``: the batch's projections, which the engine
        hands to the method's loss terms as ``out.projection`` (KD, MI terms reuse them)."""
        queries = self.projector(out.embedding)
        with torch.no_grad():
            keys = self.key_projector(self.key_model(batch.clouds).embedding)
            self.bank[batch.ids] = keys
            self.filled[batch.ids] = True
            near = non_negative_rows(self.data, batch.ids.cpu().numpy()).to(self.bank.device)
            allowed = self.filled[None, :] & ~near
        loss = asymmetric_contrastive_loss(
            queries,
            keys,
            partners(batch.positives),
            self.bank,
            allowed,
            self.num_negatives,
            temperature=self.temperature,
        )
        return loss, {"non_zero_share": 1.0, "projection": queries}

    def momentum_update(self) -> None:
        pairs = ((self.key_model, self.query_model), (self.key_projector, self.projector))
        with torch.no_grad():
            for key, query in pairs:
                for k, q in zip(key.parameters(), query.parameters()):
                    k.mul_(self.momentum).add_(q.detach(), alpha=1 - self.momentum)
                for k, q in zip(key.buffers(), query.buffers()):
                    k.copy_(q)

    def state_dict(self) -> dict:
        """Everything a resumed step needs: the projector, and mid-step the key encoder and
        the bank (both are rebuilt at the start of a step)."""

        def sd(module):
            return module.state_dict() if module is not None else None

        return {
            "projector": self.head.state_dict(),
            "key_model": sd(self.key_model),
            "key_projector": sd(self.key_projector),
            "bank": self.bank.clone() if self.bank is not None else None,
            "filled": self.filled.clone() if self.filled is not None else None,
        }

    def load_state_dict(self, state: dict) -> None:
        if state.get("projector") is None:
            return
        self.head.load_state_dict(state["projector"])  # kept until built if not built yet
        if self.key_model is not None and state.get("key_model") is not None:
            self.key_model.load_state_dict(state["key_model"])
            self.key_projector.load_state_dict(state["key_projector"])
            if state.get("bank") is not None and len(state["bank"]) == len(self.bank):
                self.bank.copy_(state["bank"])
                self.filled.copy_(state["filled"])


class ContrastiveHooks:
    """Mixed into a method (before ``Method`` in the bases) whose ``self.contrastive`` is a
    ``ContrastivePlace`` (or None: the method then trains with the engine's triplet loss): the
    place loss, the projector the optimizer updates and the momentum update after each step all
    delegate to it."""

    contrastive: Optional[ContrastivePlace]

    @property
    def place_kind(self) -> str:
        return "contrastive" if self.contrastive is not None else "triplet"

    @property
    def place_loss(self):
        return self.contrastive.loss if self.contrastive is not None else None

    def trainable_modules(self):
        return [self.contrastive.projector] if self.contrastive is not None else []

    def after_update(self, ctx: StepContext) -> None:
        if self.contrastive is not None:
            self.contrastive.momentum_update()


def non_negative_rows(data, ids: np.ndarray) -> torch.Tensor:
    """(len(ids), N) bool: element j is within the negative radius of ids[r] (or is ids[r])."""
    out = np.zeros((len(ids), len(data)), bool)
    for row, i in enumerate(ids):
        out[row, data.non_negatives[i]] = True
        out[row, i] = True
    return torch.from_numpy(out)
