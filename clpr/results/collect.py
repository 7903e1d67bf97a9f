"""A result record from a finished run folder (the only place that reads a run for a record)."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from clpr.errors import ClprError
from clpr.results import record as rec
from clpr.run import RunFolder
from clpr.run.step_store import StepStore


def definition_of(config: dict, protocol: dict, prepared: Path) -> dict:
    """A run's definition from its config, protocol and prepared folder (before it runs too)."""
    from clpr.data.artifacts import read_index
    from clpr.methods.base import build_method

    method = build_method(config["method"]["name"], config["method"].get("params") or {})
    return rec.definition(config, protocol, read_index(prepared), asdict(method.params))


def step_one_of(folder: Path, config: dict) -> dict:
    """The step-1 weights a run continued from: its own step 1, or ``initial_from``'s (or
    ``steps_from``'s, whose steps it took); trained here unless taken (also from the store)."""
    origin = config.get("initial_from") or config.get("steps_from")
    source = RunFolder(origin if origin else folder)
    taken = origin or RunFolder(folder).step_log().get(1, {}).get("taken_from")
    if not source.has_step(1):
        raise ClprError(
            f"{source.step_path(1)}: not found; the record needs the step 1 this run continued from"
        )
    state = source.load_step(1)
    return {
        "sha256": rec.weights_sha256(state.model),
        "place_kind": state.place_kind,
        "trained_here": not taken and source.path == Path(folder),
    }


def record_of_run(folder: Path, cell: rec.Cell) -> rec.ResultRecord:
    run = RunFolder(folder)
    run.require(run.CONFIG, run.PROTOCOL, run.RECALL, run.METRICS)
    config, protocol = run.config_data(), run.protocol_data()
    matrix, metrics = run.recall(), run.metrics()
    if len(matrix["steps"]) != len(protocol["steps"]):
        raise ClprError(f"{folder}: unfinished ({len(matrix['steps'])} of "
                        f"{len(protocol['steps'])} steps recorded)")  # fmt: skip
    unseen = [e for e in matrix["environments"] if e not in matrix["trained"]]
    final = metrics.get("final_recall_at_1", {})
    definition = definition_of(config, protocol, Path(config["prepared"]))
    trainer = trainer_of_step(run, len(protocol["steps"]))  # the twin's, for a twin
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
        # what trained the evaluated weights: this run, or the twin whose steps it took
        "loss_terms": trainer.loss_terms_per_step(),
        # per step: the first and the largest batch (the list a batch-wide loss ranks)
        "batch_sizes": trainer.batch_sizes_per_step(),
    }
    data = data_of(run, len(protocol["steps"]))
    if data:
        produced["data"] = data
    if trainer is not run:  # the training it evaluated, when not its own definition's
        trained = twin_of(trainer)
        if trained["definition_sha256"] != definition["sha256"]:
            produced["steps_of"] = trained
    curve = learning_curve(run)
    if curve:
        produced["learning_curve"] = curve
    return rec.ResultRecord(
        cell=cell,
        definition=definition,
        produced=produced,
        step_one=step_one_of(run.path, config),
        steps=steps_of(run.path, len(protocol["steps"])),
        versions=run.versions(),
    )


def data_of(run: RunFolder, total: int) -> dict[str, dict]:
    """Per step, keyed as ``batch_sizes``: the new environments' training scans, the replayed
    memory clouds mixed in and the optimizer updates the step made, read from the folder that
    trained it (a shared step 1's, a twin's); a step logged before these were is left out."""
    logs = {}  # per trainer folder: (step log, updates), each read once
    out = {}
    for step in range(1, total + 1):
        folder = trainer_of_step(run, step)
        if folder.path not in logs:
            logs[folder.path] = (folder.step_log(), folder.updates_per_step())
        step_log, updates = logs[folder.path]
        entry = step_log.get(step, {})
        sizes = {k: entry[k] for k in ("train_scans", "memory_clouds") if k in entry}
        if sizes and str(step) in updates:
            out[str(step)] = {**sizes, "updates": updates[str(step)]}
    return out


def trainer_of_step(run: RunFolder, step: int) -> RunFolder:
    """The folder that trained a run's ``step`` (1-based): the run, the twin whose steps it took
    (``steps_from``), a shared step 1's trainer (``initial_from``), or the run that kept the step
    in the store of trained steps (the step log's ``taken_from``)."""
    taken = run.step_log().get(step, {}).get("taken_from") or ""
    if taken.startswith("store "):
        return RunFolder(StepStore.trainer_of(Path(taken.removeprefix("store ")))["folder"])
    config = run.config_data()
    if config.get("steps_from"):
        return trainer_of_step(RunFolder(config["steps_from"]), step)
    if step == 1 and config.get("initial_from"):
        return trainer_of_step(RunFolder(config["initial_from"]), step)
    return run


def twin_of(twin: RunFolder) -> dict:
    """Which training a run that took its twin's steps (``steps_from``) evaluated: the twin's
    definition (its record's, where the ledger has one) and method."""
    config = twin.config_data()
    found = definition_of(config, twin.protocol_data(), Path(config["prepared"]))
    return {"definition_sha256": found["sha256"], "method": found["method"]}


def steps_of(folder: Path, total: int) -> list[dict]:
    """Per step: training seconds (scalars.csv) and the evaluation seconds and machine the
    engine logged (steps.json); None where a step was not trained here (a shared step 1)."""
    run = RunFolder(folder)
    train, logged = run.train_seconds_per_step(), run.step_log()
    out = []
    for step in range(1, total + 1):
        entry = logged.get(step, {})
        out.append({"step": step, "train_s": train.get(str(step)), **entry})
    return out


def learning_curve(run: RunFolder) -> dict[str, list]:
    """The run's learning curve (``eval.curve_every``) as ``{step: [[epoch, environment,
    R@1], ...]}``; {} when it recorded none (a shared step 1's curve is its leader's)."""
    out: dict[str, list] = {}
    for row in run.curve():
        out.setdefault(str(row["step"]), []).append(
            [row["epoch"], row["environment"], round(row["recall_at_1"], 4)]
        )
    return out
