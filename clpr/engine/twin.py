"""``steps_from``: a run that takes every step from another finished run whose training is its
own, and evaluates each with its own method. Runs that differ only in a method's
evaluation-only parameters (``Method.evaluation_only``: KDF's fusion), or whose method trains
as the other's (``Method.trains_as``: KDF without its losses as Base), train the same model
(tests/test_methods.py), so the second need not train again."""

from __future__ import annotations

from dataclasses import asdict

from clpr.config import RunConfig, without_observing
from clpr.errors import ClprError
from clpr.methods.base import build_method
from clpr.run import RunFolder

# what names where a run's inputs are, or how it was run, not what it trains
_HOW_RUN = {"device", "prepared", "initial_from", "steps_from", "checkpoint"}


def twin_source(cfg: RunConfig, total_steps: int) -> RunFolder:
    """The finished run of ``cfg.steps_from``, refused in one line unless it checkpointed every
    step and trained what this run would (the same config but for the method's
    evaluation-only parameters and the learning curves, which only observe)."""
    if cfg.initial_from:
        raise ClprError("steps_from and initial_from: a run takes its steps from one run")
    source = RunFolder(cfg.steps_from)
    if not source.is_complete(total_steps):
        raise ClprError(f"steps_from: {source.path} is not a finished run of {total_steps} steps")
    theirs = RunConfig.model_validate(source.config_data())
    mine, other = training_config(cfg), training_config(theirs)
    for key in sorted(mine.keys() | other.keys()):
        if mine.get(key) != other.get(key):
            raise ClprError(
                f"steps_from: {source.path} has a different '{key}' ({other.get(key)!r}); "
                f"it did not train what this run would"
            )
    return source


def training_config(cfg: RunConfig) -> dict:
    """The config as far as it decides training: the method's parameters resolved to values,
    the evaluation-only ones left out."""
    data = without_observing(cfg.model_dump(exclude=_HOW_RUN))
    method = build_method(cfg.method.name, cfg.method.params)
    other = method.trains_as()
    if other is not None:  # e.g. KDF without its losses trains as Base
        method, name = build_method(*other), other[0]
    else:
        name = cfg.method.name
    params = {k: v for k, v in asdict(method.params).items() if k not in method.evaluation_only}
    data["method"] = {"name": name, "params": params}
    return data
