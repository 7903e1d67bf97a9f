"""Training data: clouds of a ``TrainingSet`` in memory, a batch sampler that guarantees
positives, and the masks a batch carries."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from clpr.data import pointnetvlad as pnv
from clpr.data.records import TrainingSet
from clpr.errors import ClprError
from clpr.training.augment import AugmentConfig, augment_batch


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
    at least one positive in its batch. Scans without positives are never anchors.

    With ``memory_start`` and ``memory_share`` (a batch composition with a memory quota, as CCL
    and MICL draw theirs): items from ``memory_start`` on are replay-memory pairs laid out
    [a0, p0, a1, p1, ...]; every batch then holds max(2, round(share x pairs per batch)) memory
    pairs (two at least: in-memory negatives need two places), drawn cyclically from a fresh
    permutation of the memory, and the epoch is one pass over the new data. Without a share,
    memory items are ordinary items (InCloud: no quota, ~8 % of a batch)."""

    def __init__(
        self,
        ts: TrainingSet,
        batch_size: int,
        rng: np.random.Generator,
        memory_start: int | None = None,
        memory_share: float | None = None,
    ) -> None:
        if batch_size < 2:
            raise ClprError(f"batch_size must be >= 2, got {batch_size}")
        self.ts, self.batch_size, self.rng = ts, batch_size, rng
        self.anchors = np.flatnonzero(ts.positives.counts() > 0)
        if len(self.anchors) == 0:
            raise ClprError(f"environment '{ts.env}' has no scan with a positive")
        self.memory_pairs = np.zeros(0, dtype=np.int64)
        self.memory_share = memory_share
        if memory_share and memory_start is not None and memory_start < len(ts):
            self.memory_pairs = np.arange(memory_start, len(ts), 2)
            self.anchors = self.anchors[self.anchors < memory_start]
            if len(self.anchors) == 0:
                raise ClprError(f"environment '{ts.env}' has no new scan with a positive")

    def memory_pairs_per_batch(self) -> int:
        if len(self.memory_pairs) == 0:
            return 0
        wanted = max(2, round(self.memory_share * self.batch_size / 2))
        # no pair twice in a batch; one new pair at least
        return min(wanted, len(self.memory_pairs), max(self.batch_size // 2 - 1, 1))

    def epoch(self) -> list[np.ndarray]:
        """One pass: pairs drawn without reusing elements where possible."""
        quota = self.memory_pairs_per_batch()
        new_size = self.batch_size - 2 * quota
        memory = self._memory_stream()
        unused = set(self.anchors.tolist())
        order = self.rng.permutation(self.anchors)
        batches, current = [], []

        def flush():
            starts = [next(memory) for _ in range(quota)]
            batches.append(np.array(current + [x for m in starts for x in (m, m + 1)]))

        for a in order:
            if a not in unused:
                continue
            unused.discard(a)
            cands = self.ts.positives[a]
            fresh = [c for c in cands if c in unused]
            p = int(self.rng.choice(fresh if fresh else cands))
            unused.discard(p)
            current += [int(a), p]
            if len(current) >= new_size:
                flush()
                current = []
        if current and len(current) + 2 * quota >= 4:  # a last partial batch: pairs, negatives
            flush()
        return batches

    def _memory_stream(self):
        """Memory pair starts, each permutation of the memory used up before the next."""
        while len(self.memory_pairs):
            yield from (int(m) for m in self.rng.permutation(self.memory_pairs))
