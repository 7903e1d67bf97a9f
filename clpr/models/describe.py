"""Descriptors of many clouds: the one batched, gradient-free loop that the engine's evaluation,
the memory policies, the place recogniser and ``clpr index`` all use, and the eval-mode guard
around it."""

from __future__ import annotations

import contextlib
from typing import Callable, Optional, Sequence

import numpy as np
import torch

Describe = Callable[[np.ndarray], np.ndarray]  # (B, P, 3) float32 clouds -> (B, D)


@contextlib.contextmanager
def eval_mode(*modules):
    """``modules`` (None ones skipped) in eval mode inside, each back in its own mode after."""
    kept = [(m, m.training) for m in modules if m is not None]
    for module, _ in kept:
        module.eval()
    try:
        yield
    finally:
        for module, training in kept:
            module.train(training)


def on_device(fn: Callable[[torch.Tensor], torch.Tensor], device, transform=None) -> Describe:
    """A ``Describe`` of a torch function: the batch moved to ``device`` (``transform`` applied
    on the CPU first, e.g. an augmentation), the (B, D) result back as float32 numpy."""

    def describe(clouds: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(clouds)
        if transform is not None:
            x = transform(x)
        return fn(x.to(device)).float().cpu().numpy()

    return describe


def describe_in_batches(
    describe: Describe,
    clouds: Sequence,
    batch: int,
    progress: Optional[Callable[[int], None]] = None,
) -> np.ndarray:
    """(N, D) float32: ``describe`` over ``clouds`` (an array, or any sequence whose slices are
    (B, P, 3) arrays, e.g. scan files read on demand) in batches of ``batch``, without
    gradients; ``progress(n)`` after each batch of n clouds."""
    parts = []
    with torch.no_grad():
        for start in range(0, len(clouds), batch):
            x = np.asarray(clouds[start : start + batch])
            parts.append(describe(x))
            if progress is not None:
                progress(len(x))
    if not parts:
        return np.zeros((0, 0), np.float32)
    return np.concatenate(parts).astype(np.float32, copy=False)
