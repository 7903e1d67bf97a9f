"""Training data: clouds of a ``TrainingSet`` in memory, a batch sampler that guarantees
positives, and the masks a batch carries."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from clpr.data import pointnetvlad as pnv
from clpr.data.augment import AugmentConfig, augment_batch
from clpr.data.records import TrainingSet
from clpr.errors import ClprError


@dataclass
class Batch:
    """A training batch. ``positives[i, j]``: j is within the positive radius of i (never i
    itself); ``negatives[i, j]``: j is farther than the negative radius of i."""

    clouds: torch.Tensor  # (B, N, 3) float32
    positives: torch.Tensor  # (B, B) bool
    negatives: torch.Tensor  # (B, B) bool
    ids: torch.Tensor  # (B,) index in the training set
    from_memory: Optional[torch.Tensor] = None  # (B,) bool: a replayed cloud of a past step

    def to(self, device) -> "Batch":
        memory = self.from_memory.to(device) if self.from_memory is not None else None
        return Batch(
            self.clouds.to(device),
            self.positives.to(device),
            self.negatives.to(device),
            self.ids.to(device),
            memory,
        )


def load_training_clouds(ts: TrainingSet, root: Path) -> np.ndarray:
    """All clouds of a training set, (N, 4096, 3) float32 (48 KB each)."""
    return pnv.read_clouds(root, ts.rel_paths)


def masks(ts: TrainingSet, ids: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    ids = np.asarray(ids)
    pos = np.zeros((len(ids), len(ids)), bool)
    nonneg = np.zeros_like(pos)
    for row, i in enumerate(ids):
        pos[row] = np.isin(ids, ts.positives[i])
        nonneg[row] = np.isin(ids, ts.non_negatives[i])
    return torch.from_numpy(pos), torch.from_numpy(~nonneg)


def make_batch(
    ts: TrainingSet,
    clouds: np.ndarray,
    ids: np.ndarray,
    augment: AugmentConfig | None = None,
    generator: torch.Generator | None = None,
    memory_start: int | None = None,
) -> Batch:
    """The batch of ``ids`` (items from ``memory_start`` on are replayed memory). With
    ``augment`` (training) its clouds are augmented here, in the data pipeline, so no method or
    backbone can forget to."""
    pos, neg = masks(ts, ids)
    batch_clouds = torch.from_numpy(clouds[ids])
    if augment is not None and augment.enabled:
        if generator is None:
            raise ValueError("augmentation needs a torch.Generator (for reproducible runs)")
        batch_clouds = augment_batch(batch_clouds, augment, generator)
    ids_t = torch.as_tensor(ids)
    from_memory = ids_t >= memory_start if memory_start is not None else None
    return Batch(batch_clouds, pos, neg, ids_t, from_memory)


class PairBatchSampler:
    """MinkLoc3D's sampler: each batch is made of (anchor, positive) pairs, so every element has
    at least one positive in its batch. Scans without positives are never anchors."""

    def __init__(self, ts: TrainingSet, batch_size: int, rng: np.random.Generator) -> None:
        if batch_size < 2:
            raise ClprError(f"batch_size must be >= 2, got {batch_size}")
        self.ts, self.batch_size, self.rng = ts, batch_size, rng
        self.anchors = np.flatnonzero(ts.positives.counts() > 0)
        if len(self.anchors) == 0:
            raise ClprError(f"environment '{ts.env}' has no scan with a positive")

    def epoch(self) -> list[np.ndarray]:
        """One pass: pairs drawn without reusing elements where possible."""
        unused = set(self.anchors.tolist())
        order = self.rng.permutation(self.anchors)
        batches, current = [], []
        for a in order:
            if a not in unused:
                continue
            unused.discard(a)
            cands = self.ts.positives[a]
            fresh = [c for c in cands if c in unused]
            p = int(self.rng.choice(fresh if fresh else cands))
            unused.discard(p)
            current += [int(a), p]
            if len(current) >= self.batch_size:
                batches.append(np.array(current))
                current = []
        if len(current) >= 4:  # a last partial batch still has pairs and negatives
            batches.append(np.array(current))
        return batches
