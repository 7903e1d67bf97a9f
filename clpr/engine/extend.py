"""One more continual step appended to a finished run (``clpr train --extend``).

The new step trains one new environment with the run's own method and config: the teacher is
the run's last model, its replay memory is updated by its policy, a fusing method fuses with it.
It is evaluated on every environment the run evaluated that the prepared folder holds, plus the
new one; the recall matrix gains a row and a column. What the engine gets is a protocol one step
longer and the run's final checkpoint as the state at that step's start (exactly the state an
uninterrupted run of the longer protocol has there), so extending a run equals training the
longer protocol in one go (tested).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clpr.config import RunConfig
from clpr.data.artifacts import read_index
from clpr.errors import ClprError
from clpr.methods.base import build_method
from clpr.protocol import EnvironmentEntry, Protocol, Step, check_prepared
from clpr.run import Checkpoint, RunFolder
from clpr.run.checkpoint import weights_sha256


@dataclass
class Extension:
    cfg: RunConfig  # the run's config, reading the given prepared folder
    protocol: Protocol  # the run's protocol and the new step
    start: Checkpoint  # the state at the new step's start
    parent: dict  # what parent.json records


def plan_extension(parent: RunFolder, env: str, prepared: Path | None, out: Path) -> Extension:
    """Everything checked before anything is written: a finished, idle run; a new environment
    with training tuples and an evaluation set; every trained environment evaluable."""
    cfg, protocol = parent.definition()
    steps = len(protocol.steps)
    if not parent.is_complete(steps):
        raise ClprError(f"{parent}: not a finished run (extend a run whose every step is recorded)")
    parent.refuse_if_locked()
    prepared = Path(prepared or cfg.prepared or "")
    longer = extended_protocol(protocol, read_index(prepared), env, prepared)
    check_prepared(longer, prepared)
    build_method(cfg.method.name, cfg.method.params).check_protocol(len(longer.steps))
    last = parent.load_step(steps)
    protocol_file = (Path(out) / RunFolder.PROTOCOL).resolve()
    new_cfg = cfg.model_copy(update={"prepared": str(prepared), "protocol": str(protocol_file)})
    info = {"run": str(parent.path.resolve()), "steps": steps, "protocol": protocol.name,
            "weights_sha256": weights_sha256(last.model)}  # fmt: skip
    return Extension(new_cfg, longer, _at_new_step(last, protocol, longer), info)


def extended_protocol(protocol: Protocol, index: dict, env: str, prepared: Path) -> Protocol:
    trained = protocol.trained_environments()
    if env in trained:
        raise ClprError(
            f"--env {env}: the run trained it already; extend it with a new environment"
        )
    entries = index["environments"]
    if "train" not in entries.get(env, {}) or "eval" not in entries.get(env, {}):
        have = ", ".join(sorted(e for e in entries if "train" in entries[e])) or "none"
        raise ClprError(
            f"{prepared}: holds no training tuples and evaluation set of '{env}' (environments "
            f"with training tuples: {have}); prepare it first (clpr prepare ... --add)"
        )

    def evaluable(e: str) -> bool:
        return all("eval" in entries.get(s, {}) for s in protocol.environments[e].sets(e))

    known = [e for e in protocol.evaluated_environments() if evaluable(e)]
    lost = [e for e in trained if e not in known]
    if lost:
        raise ClprError(
            f"{prepared}: holds no evaluation set of '{lost[0]}', which the run trained (its "
            f"forgetting is measured at every step): prepare '{env}' into the run's prepared "
            f"folder (clpr prepare ... --out {prepared} --add) or give a folder holding both"
        )
    environments = dict(protocol.environments)
    if environments.get(env) is None or environments[env].train_positive_m is None:
        environments[env] = _entry(entries[env])
    step = Step(train=[env], evaluate=[e for e in known if e != env] + [env])
    return Protocol(
        name=f"{protocol.name}+{env}",
        description=f"{protocol.name}, then {env}",
        prepared=str(prepared),
        environments=environments,
        steps=[*protocol.steps, step],
    )


def _entry(prepared_env: dict) -> EnvironmentEntry:
    """The protocol entry of an environment from what ``clpr prepare`` recorded of it."""
    th = prepared_env["thresholds"]
    return EnvironmentEntry(
        style=prepared_env["eval_style"],
        test_m=th["test_m"],
        train_positive_m=th["train_positive_m"],
        train_negative_m=th["train_negative_m"],
        time_window_s=th.get("time_window_s"),
    )


def _at_new_step(last: Checkpoint, old: Protocol, new: Protocol) -> Checkpoint:
    """The run's final state with its matrices laid out for the longer protocol (one more row,
    the new environment's column): the state a run of ``new`` has before its last step."""
    names, new_names = old.evaluated_environments(), new.evaluated_environments()

    def widened(rows) -> list:
        out = np.full((len(new.steps), len(new_names)), np.nan)
        source = np.array(rows, dtype=float)
        for k, name in enumerate(names):
            if name in new_names:
                out[: len(source), new_names.index(name)] = source[:, k]
        return out.tolist()

    return Checkpoint(
        next_step=len(old.steps), epoch=0, backbone=last.backbone, place_kind=last.place_kind,
        model=last.model, method=last.method, memory=last.memory, rng=last.rng,
        recall=widened(last.recall), recall_at_1pct=widened(last.recall_at_1pct),
        global_epoch=last.global_epoch,
    )  # fmt: skip
