"""What of a run's random state and logs a checkpoint carries, and how a resumed run uses it."""

from __future__ import annotations

import numpy as np
import torch

from clpr.run.checkpoint import Checkpoint


def rng_state(rng: np.random.Generator, generator: torch.Generator) -> dict:
    return {
        "numpy": rng.bit_generator.state,
        "augment": generator.get_state(),
        "torch": torch.get_rng_state(),
    }


def set_rng_state(state: dict, rng: np.random.Generator, generator: torch.Generator) -> None:
    rng.bit_generator.state = state["numpy"]
    generator.set_state(state["augment"])
    torch.set_rng_state(state["torch"])


def logged_rows(state: Checkpoint | None):
    """Which per-epoch log rows a resumed run keeps: (1-based step, epoch) <= the checkpoint's."""
    if state is None:
        return None
    step, epoch = state.next_step + 1, state.epoch
    return lambda s, e: s < step or (s == step and e <= epoch)
