"""A result record from a finished run folder (the only place that reads a run for a record)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import yaml

from clpr.errors import ClprError
from clpr.results import record as rec


def definition_of(config: dict, protocol: dict, prepared: Path) -> dict:
    """A run's definition from its config, protocol and prepared folder (before it runs too)."""
    from clpr.data.prepare import read_index
    from clpr.methods.base import build_method

    method = build_method(config["method"]["name"], config["method"].get("params") or {})
    return rec.definition(config, protocol, read_index(prepared), asdict(method.params))


def step_one_of(folder: Path, config: dict) -> dict:
    """The step-1 weights a run continued from: its own step 1, or ``initial_from``'s."""
    from clpr.engine.checkpoint import safe_load
    from clpr.engine.rundir import step_checkpoint

    source = Path(config["initial_from"]) if config.get("initial_from") else folder
    path = step_checkpoint(source, 1)
    if not path.is_file():
        raise ClprError(f"{path}: not found; the record needs the step 1 this run continued from")
    state = safe_load(path, path)
    return {
        "sha256": rec.weights_sha256(state["model"]),
        "place_kind": state.get("place_kind", "triplet"),
        "trained_here": source == folder,
    }


def record_of_run(folder: Path, cell: rec.Cell) -> rec.ResultRecord:
    folder = Path(folder)
    for name in ("config.yaml", "protocol.yaml", "recall_matrix.json", "metrics.json"):
        if not (folder / name).is_file():
            raise ClprError(f"{folder}: not a finished run folder ({name} missing)")
    config = yaml.safe_load((folder / "config.yaml").read_text())
    protocol = yaml.safe_load((folder / "protocol.yaml").read_text())
    matrix = json.loads((folder / "recall_matrix.json").read_text())
    metrics = json.loads((folder / "metrics.json").read_text())
    if len(matrix["steps"]) != len(protocol["steps"]):
        raise ClprError(f"{folder}: unfinished ({len(matrix['steps'])} of "
                        f"{len(protocol['steps'])} steps recorded)")  # fmt: skip
    unseen = [e for e in matrix["environments"] if e not in matrix["trained"]]
    final = metrics.get("final_recall_at_1", {})
    produced = {
        "environments": matrix["environments"],
        "trained": matrix["trained"],
        "steps": matrix["steps"],
        "recall_at_1": matrix["recall_at_1"],
        "recall_at_1pct": matrix.get("recall_at_1pct"),
        "mean_recall_at_1": rec._finite(metrics["mean_recall_at_1"]),
        "forgetting": rec._finite(metrics["forgetting"]),
        "forgetting_per_env": metrics.get("forgetting_per_env", {}),
        "unseen_recall_at_1": {e: final.get(e) for e in unseen},
        "loss_terms": rec.loss_terms_per_step(folder / "scalars.csv"),
    }
    versions = json.loads((folder / "versions.json").read_text())
    return rec.ResultRecord(
        cell=cell,
        definition=definition_of(config, protocol, Path(config["prepared"])),
        produced=produced,
        step_one=step_one_of(folder, config),
        steps=steps_of(folder, len(protocol["steps"])),
        versions=versions,
    )


def steps_of(folder: Path, total: int) -> list[dict]:
    """Per step: training seconds (scalars.csv) and the evaluation seconds and machine the
    engine logged (steps.json); None where a step was not trained here (a shared step 1)."""
    from clpr.engine.rundir import read_step_log

    train = rec.train_seconds_per_step(folder / "scalars.csv")
    logged = read_step_log(folder)
    out = []
    for step in range(1, total + 1):
        entry = logged.get(step, {})
        out.append({"step": step, "train_s": train.get(str(step)), **entry})
    return out
