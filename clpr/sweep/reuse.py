"""Finished runs of other sweep folders that a sweep can reuse instead of training again.

A cell whose whole config equals a finished run's (``initial_from`` and ``steps_from`` aside:
steps taken from elsewhere give the same result as steps trained in place) is that run. The
steps of those folders also go into the store of trained steps (``clpr.sweep.store_seeding``),
so that a cell sharing a step 1 with them takes it: seeds pair across sweeps (Table IV's and V's
cells share Table II's step 1) and no step is paid twice.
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
    """Run folders under ``roots`` with every step of their protocol recorded."""
    runs = []
    for root in roots:
        if not Path(root).is_dir():
            raise ClprError(f"reuse_from {root}: not a folder")
        for config_file in sorted(Path(root).rglob(RunFolder.CONFIG)):
            folder = config_file.parent
            if not RunFolder(folder).has_step(1):
                continue
            total_steps = len(RunFolder(folder).protocol_data()["steps"])
            if is_complete(folder, total_steps):
                cfg = RunConfig.model_validate(read_yaml_mapping(config_file, "run config"))
                runs.append(FinishedRun(folder, cfg))
    return runs
