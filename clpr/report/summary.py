"""Read a run folder into a ``RunSummary`` (the report's only I/O on run folders)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clpr.eval.continual import forgetting, mean_final_recall
from clpr.run import RunFolder


@dataclass
class RunSummary:
    path: Path
    label: str  # method and its non-default parameters
    method: str
    backbone: str
    seed: int
    environments: list[str]
    trained: list[str]  # environments some step trains (mR@1 and F are over these)
    steps: list[str]
    recall_at_1: np.ndarray  # (steps, environments), NaN where not evaluated
    recall_at_1pct: np.ndarray
    total_steps: int  # steps of the protocol (a finished run has them all)

    @property
    def trained_columns(self) -> list[int]:
        return [self.environments.index(e) for e in self.trained]

    @property
    def mean_recall(self) -> float:
        return mean_final_recall(self.recall_at_1[:, self.trained_columns])

    @property
    def forgetting(self) -> float:
        return forgetting(self.recall_at_1[:, self.trained_columns])

    @property
    def complete(self) -> bool:
        return len(self.steps) == self.total_steps


def label_of(method: dict) -> str:
    params = method.get("params") or {}
    if not params:
        return method["name"]
    return method["name"] + " (" + ", ".join(f"{k}={v}" for k, v in sorted(params.items())) + ")"


def _matrix(rows) -> np.ndarray:
    return np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float)


def load_run(path: Path) -> RunSummary:
    folder = RunFolder(path)
    folder.require(folder.CONFIG, folder.PROTOCOL, folder.RECALL)
    config, protocol, recall = folder.config_data(), folder.protocol_data(), folder.recall()
    r1 = _matrix(recall["recall_at_1"])
    r1pct = _matrix(recall.get("recall_at_1pct") or np.full(r1.shape, np.nan).tolist())
    trained = recall.get("trained")
    if trained is None:  # written before "trained" was recorded: from the protocol
        trained = []
        for step in protocol["steps"]:
            trained += [e for e in step["train"] if e not in trained]
    return RunSummary(
        path=folder.path,
        label=label_of(config["method"]),
        method=config["method"]["name"],
        backbone=config["backbone"]["name"],
        seed=int(config.get("seed", 0)),
        environments=list(recall["environments"]),
        trained=[e for e in trained if e in recall["environments"]],
        steps=list(recall["steps"]),
        recall_at_1=r1,
        recall_at_1pct=r1pct,
        total_steps=len(protocol["steps"]),
    )
