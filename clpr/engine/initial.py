"""``initial_from``: a run starting from another run's step 1, checked to be this run's step 1."""

from __future__ import annotations

from pathlib import Path

from clpr.config import OptimConfig, RunConfig
from clpr.errors import ClprError
from clpr.run import RunFolder
from clpr.run.checkpoint import Checkpoint


def load_initial(cfg: RunConfig, place_kind: str) -> Checkpoint:
    """The step-1 checkpoint of ``cfg.initial_from``, refused in one line when its step 1 is not
    the one this run would train (``place_kind``: the loss this run's method trains step 1 with)."""
    source = RunFolder(cfg.initial_from)
    if not source.has_step(1):
        raise ClprError(
            f"initial_from: {source.step_path(1)} not found (is it a finished step 1 of a run?)"
        )
    raw = source.config_data()
    _check_same_step_one(RunConfig.model_validate(raw).model_dump(), cfg, source.path)
    theirs = OptimConfig.model_validate(raw["optim"])
    for key in ("lr", "weight_decay", "gamma"):
        if getattr(theirs, key) != getattr(cfg.optim, key):
            raise ClprError(f"initial_from: {source} has a different 'optim.{key}'")
    if theirs.schedule(0) != cfg.optim.schedule(0):
        raise ClprError(f"initial_from: {source} trained step 1 for other epochs/milestones")
    state = source.load_step(1)
    if state.place_kind != place_kind:
        raise ClprError(
            f"initial_from: {source} trained step 1 with the {state.place_kind} loss, "
            f"method '{cfg.method.name}' uses the {place_kind} loss"
        )
    return state


def _check_same_step_one(other: dict, cfg: RunConfig, source: Path) -> None:
    """``other``: the source's config, validated (keys added to clpr since that run was made
    compare as their defaults)."""
    mine = cfg.model_dump()
    policy = other["memory"]["policy"]
    chosen = None if policy == "random" else policy
    # memory.share only shapes the batches of later steps; a memory policy other than the
    # shared step's chooses again from the loaded model (clpr.engine.memory_update)
    for key in ("share", "policy", "policy_params"):
        theirs, ours = other["memory"].pop(key, None), mine["memory"].pop(key, None)
        if key != "share" and chosen and theirs != ours:
            raise ClprError(
                f"initial_from: {source} chose its memory with policy {chosen}; this run's "
                f"memory.{key} differs (start from a run with the random policy, whose draw "
                f"every policy can redo)"
            )
    for key in ("seed", "protocol", "backbone", "memory", "batch", "loss", "augment"):
        if other.get(key) != mine[key]:
            raise ClprError(
                f"initial_from: {source} has a different '{key}' ({other.get(key)!r}); "
                f"its step 1 is not this run's step 1"
            )
