"""The replay memory's update after a step, with the configured policy (``memory.policy``,
``clpr.training.memory_policies``).

The random draw of ``ReplayMemory.update`` always runs first on the engine's generator, so the
engine's random stream advances alike under every policy (a run with another policy can start
from a shared step 1 and get what it would have got training step 1 itself); a policy other than
``random`` then replaces that draw with its own choice, made with a generator of its own seeded by
(seed, step, environment) from the embeddings of the model that has just learnt the step.
"""

from __future__ import annotations

import numpy as np
import torch

from clpr.models.describe import describe_in_batches, eval_mode, on_device
from clpr.training.augment import AugmentConfig, augment_batch
from clpr.training.memory import ReplayMemory
from clpr.training.memory_policies import Candidates, MemoryPolicy


def embed(model, clouds: np.ndarray, device, batch: int, augment=None, generator=None):
    """(N, D) float32 embeddings in eval mode; with ``augment`` of an augmented copy."""
    transform = None if augment is None else (lambda x: augment_batch(x, augment, generator))
    describe = on_device(lambda x: model(x).embedding, device, transform)
    with eval_mode(model):
        return describe_in_batches(describe, clouds, batch)


class MemoryUpdater:
    def __init__(self, policy: MemoryPolicy, seed: int, augment: AugmentConfig, batch: int):
        self.policy, self.seed, self.augment, self.batch = policy, seed, augment, batch

    def after_step(self, memory: ReplayMemory, names, envs, model, device, step: int, *, rng):
        """``memory`` updated in place with the step's environments ``names``."""
        for k, name in enumerate(names):
            before = ReplayMemory(memory.capacity, list(memory.pairs), list(memory.envs))
            memory.update(name, envs[name].train, rng)  # the shared random stream
            if self.policy.needs_embeddings:
                chosen = self.choose(before, name, envs, model, device, (step, k))
                memory.pairs, memory.envs = chosen.pairs, chosen.envs

    def choose(self, before: ReplayMemory, name: str, envs, model, device, where) -> ReplayMemory:
        """``before`` with ``name`` added by the policy: older environments cut to their new
        quotas (``policy.keep``), ``name``'s quota filled (``policy.select``)."""
        rng = np.random.default_rng([self.seed, *where])
        generator = torch.Generator().manual_seed(int(rng.integers(2**31)))
        envs_now = before.envs + [name]
        quota = before.quotas(envs_now)
        kept, kept_embeddings = [], []
        for e in before.envs:
            mine = [p for p in before.pairs if p.env == e]
            if not mine:
                continue
            trim = len(mine) > quota[e]
            emb, aug = self._pair_embeddings(mine, envs[e].clouds, model, device, generator, trim)
            if trim:
                row = {id(p): j for j, p in enumerate(mine)}  # keep returns a subset of mine
                mine = self.policy.keep(mine, quota[e], emb, aug, rng)
                emb = emb[[row[id(p)] for p in mine]]
            kept += mine
            kept_embeddings.append(emb.reshape(-1, emb.shape[-1]))  # anchor, positive, ...
        # the kept pairs' embeddings are the ones keep used: each stored cloud is embedded once
        stored = np.concatenate(kept_embeddings) if kept else None
        clouds = envs[name].clouds
        cand = Candidates(name, envs[name].train, embed(model, clouds, device, self.batch))
        if self.policy.needs_augmented:
            cand.augmented = embed(model, clouds, device, self.batch, self.augment, generator)
        new = self.policy.select(cand, quota[name], stored, rng)
        return ReplayMemory(before.capacity, kept + new, envs_now)

    def _pair_embeddings(self, pairs, clouds, model, device, generator, augmented: bool):
        flat = np.stack([clouds[i] for p in pairs for i in (p.anchor, p.positive)])
        emb = embed(model, flat, device, self.batch).reshape(len(pairs), 2, -1)
        aug = None
        if augmented and self.policy.needs_augmented:
            aug = embed(model, flat, device, self.batch, self.augment, generator)
            aug = aug.reshape(len(pairs), 2, -1)
        return emb, aug
