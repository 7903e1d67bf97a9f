"""Checkpoints that a crash can never make wrong.

* ``checkpoints/last.pt``: the state to continue from (after the last epoch or step), rewritten
  atomically (temp file + fsync + rename) and carrying a SHA-256 of its payload, so a truncated
  or corrupted file is refused, never loaded as valid.
* ``checkpoints/step_N.pt``: the model after step N (plain torch files, also atomic).
* Guards: a non-finite loss term or weight stops training with a message naming the step, epoch
  and term; the last good checkpoint is left untouched.
"""

from __future__ import annotations

import hashlib
import io
import math
from pathlib import Path

import numpy as np
import torch
import yaml

from clpr.config import OptimConfig, RunConfig
from clpr.engine.rundir import step_checkpoint
from clpr.errors import ClprError
from clpr.io.atomic import atomic_write

FORMAT = 1
MAGIC = b"CLPR-CHECKPOINT-1 "


def safe_load(source, path: Path):
    """``torch.load`` with ``weights_only=True``: tensors, numbers, strings and plain containers
    only, so a shared run folder cannot run code (a pickled ``__reduce__`` payload is refused,
    never executed). Every file clpr writes is of that kind."""
    try:
        return torch.load(source, map_location="cpu", weights_only=True)
    except Exception as exc:  # UnpicklingError for foreign objects, others for damaged files
        reason = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise ClprError(
            f"{path}: refused to load: not a plain clpr checkpoint (tensors and plain "
            f"containers only; clpr never runs code from a checkpoint): {reason}"
        ) from None


def last_path(run_dir: Path) -> Path:
    return Path(run_dir) / "checkpoints" / "last.pt"


def save_last(run_dir: Path, state: dict) -> None:
    buf = io.BytesIO()
    torch.save(state, buf)
    payload = buf.getvalue()
    digest = hashlib.sha256(payload).hexdigest().encode("ascii")
    kept = (
        "training stopped, the last good checkpoint is kept: free space, then "
        f"clpr train --resume {run_dir}"
    )
    with atomic_write(last_path(run_dir), "wb", kept) as handle:
        handle.write(MAGIC + digest + b"\n" + payload)


def load_last(run_dir: Path) -> dict | None:
    path = last_path(run_dir)
    if not path.is_file():
        return None
    raw = path.read_bytes()
    head, _, payload = raw.partition(b"\n")
    if not head.startswith(MAGIC) or len(head) != len(MAGIC) + 64:
        raise ClprError(f"{path}: not a clpr checkpoint (bad header)")
    if hashlib.sha256(payload).hexdigest().encode("ascii") != head[len(MAGIC) :]:
        raise ClprError(f"{path}: checksum mismatch (truncated or corrupted checkpoint)")
    return safe_load(io.BytesIO(payload), path)


def remove_last(run_dir: Path) -> None:
    last_path(run_dir).unlink(missing_ok=True)


def logged_rows(state: dict | None):
    """Which scalars.csv rows a resumed run keeps: (1-based step, epoch) <= the checkpoint's."""
    if state is None:
        return None
    step, epoch = state["next_step"] + 1, state["epoch"]
    return lambda s, e: s < step or (s == step and e <= epoch)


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


def check_terms(terms: dict, step: int, epoch: int, run_dir: Path) -> None:
    for name, value in terms.items():
        v = float(value.detach())
        if not math.isfinite(v):
            raise ClprError(
                f"step {step + 1}, epoch {epoch + 1}: loss term '{name}' is {v}; training "
                f"stopped, the last good checkpoint is kept in {Path(run_dir) / 'checkpoints'} "
                f"(clpr train --resume {run_dir} after fixing the cause)"
            )


def check_weights(model: torch.nn.Module, step: int, epoch: int, run_dir: Path) -> None:
    for name, p in model.named_parameters():
        if not torch.isfinite(p).all():
            raise ClprError(
                f"step {step + 1}, epoch {epoch + 1}: weight '{name}' is not finite; training "
                f"stopped, the last good checkpoint is kept in {Path(run_dir) / 'checkpoints'}"
            )


def load_initial(cfg: RunConfig, method) -> dict:
    """The step-1 checkpoint of ``cfg.initial_from``, checked to match this run's step 1."""
    source = Path(cfg.initial_from)
    path = step_checkpoint(source, 1)
    if not path.is_file():
        raise ClprError(f"initial_from: {path} not found (is it a finished step 1 of a run?)")
    raw = yaml.safe_load((source / "config.yaml").read_text())
    # validated: keys added to clpr since that run was made compare as their defaults
    other, mine = RunConfig.model_validate(raw).model_dump(), cfg.model_dump()
    policy = other["memory"]["policy"]
    other["memory_policy_chosen"] = None if policy == "random" else policy
    # memory.share only shapes the batches of later steps; a memory policy other than the
    # shared step's chooses again from the loaded model (clpr.engine.memory_update)
    for key in ("share", "policy", "policy_params"):
        theirs, ours = other["memory"].pop(key, None), mine["memory"].pop(key, None)
        if key != "share" and other["memory_policy_chosen"] and theirs != ours:
            raise ClprError(
                f"initial_from: {source} chose its memory with policy "
                f"{other['memory_policy_chosen']}; this run's memory.{key} differs (start from "
                f"a run with the random policy, whose draw every policy can redo)"
            )
    for key in ("seed", "protocol", "backbone", "memory", "batch", "loss", "augment"):
        if other.get(key) != mine[key]:
            raise ClprError(
                f"initial_from: {source} has a different '{key}' ({other.get(key)!r}); "
                f"its step 1 is not this run's step 1"
            )
    theirs = OptimConfig.model_validate(raw["optim"])
    for key in ("lr", "weight_decay", "gamma"):
        if getattr(theirs, key) != getattr(cfg.optim, key):
            raise ClprError(f"initial_from: {source} has a different 'optim.{key}'")
    if theirs.schedule(0) != cfg.optim.schedule(0):
        raise ClprError(f"initial_from: {source} trained step 1 for other epochs/milestones")
    state = safe_load(path, path)
    if state.get("place_kind", "triplet") != method.place_kind:
        raise ClprError(
            f"initial_from: {source} trained step 1 with the {state.get('place_kind')} loss, "
            f"method '{cfg.method.name}' uses the {method.place_kind} loss"
        )
    return state
