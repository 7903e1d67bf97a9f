"""Finished runs of other sweep folders that a sweep can reuse instead of training again.

A cell whose whole config equals a finished run's (``initial_from`` aside: a shared step 1 gives
the same result as one trained in place) is that run; a cell that would train its own step 1
starts from a run whose step 1 is the same. Seeds then pair across sweeps (Table IV's and V's
cells share Table II's step 1) and no cell is paid twice.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from clpr.config import RunConfig, without_observing
from clpr.errors import ClprError
from clpr.io.yamlfile import read_yaml_mapping
from clpr.methods.base import build_method
from clpr.run import RunFolder


@dataclass
class FinishedRun:
    folder: Path
    config: RunConfig
    place_kind: str
    complete: bool  # every protocol step recorded (otherwise step 1 at least)


def run_key(cfg: RunConfig) -> str:
    """The whole config with the method's parameters resolved to their values (``{}`` and the
    defaults spelled out are the same run), without ``initial_from``, ``steps_from`` and what
    only observes the run (``clpr.config.OBSERVING``: learning curves)."""
    data = without_observing(cfg.model_dump(exclude={"initial_from", "steps_from"}))
    method = build_method(cfg.method.name, cfg.method.params)
    data["method"] = {"name": cfg.method.name, "params": asdict(method.params)}
    return json.dumps(data, sort_keys=True, default=str)


def is_complete(folder: Path, total_steps: int) -> bool:
    """Every step recorded in the recall matrix and checkpointed."""
    return RunFolder(folder).is_complete(total_steps)


def finished_runs(roots: list[Path]) -> list[FinishedRun]:
    """Run folders under ``roots`` that finished step 1 at least (checkpoint on disk); complete:
    every step of the protocol the run recorded."""
    runs = []
    for root in roots:
        if not Path(root).is_dir():
            raise ClprError(f"reuse_from {root}: not a folder")
        for config_file in sorted(Path(root).rglob(RunFolder.CONFIG)):
            folder = config_file.parent
            if not RunFolder(folder).has_step(1):
                continue
            cfg = RunConfig.model_validate(read_yaml_mapping(config_file, "run config"))
            total_steps = len(RunFolder(folder).protocol_data()["steps"])
            complete = is_complete(folder, total_steps)
            kind = build_method(cfg.method.name, cfg.method.params).place_kind
            runs.append(FinishedRun(folder, cfg, kind, complete))
    return runs
