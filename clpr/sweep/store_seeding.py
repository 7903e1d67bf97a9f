"""The steps run folders hold already, kept in the store of trained steps before a sweep runs
(keyed with the machine each step trained on, so that only that machine's runs take it):
its own cells' folders (a sweep begun before it had a store, or interrupted) and the folders it
reuses (``reuse_from``, ``reuse_sweeps``). A cell then takes them by key instead of training
them again; each entry names the folder that trained the step (the cell that
others take it from)."""

from __future__ import annotations

from pathlib import Path

from clpr.engine.environments import load_environments
from clpr.engine.step_keys import data_of, step_key
from clpr.errors import ClprError
from clpr.machine import numerics_of
from clpr.methods.base import build_method
from clpr.results.collect import trainer_of_step
from clpr.run import RunFolder
from clpr.run.step_store import StepStore


def run_folders(roots: list[Path]) -> list[Path]:
    """Every run folder under ``roots`` (a root may be one)."""
    out = []
    for root in roots:
        if (Path(root) / RunFolder.CONFIG).is_file():
            out.append(Path(root))
        elif Path(root).is_dir():
            out += sorted(p.parent for p in Path(root).rglob(RunFolder.CONFIG))
    return out


def keep_steps_of(store: StepStore, folders: list[Path]) -> int:
    """Keep in ``store`` every step checkpoint of ``folders`` it lacks; returns how many were
    added. A folder whose data is not on this machine is passed over (its steps cannot be
    keyed)."""
    hashes: dict[tuple, dict] = {}  # per (prepared folder, protocol): the data hashes, once
    added = 0
    for folder in folders:
        run = RunFolder(folder)
        if not run.has_step(1) or not run.path.joinpath(RunFolder.PROTOCOL).is_file():
            continue
        if _kept_already(store, run):  # its logged keys are all there: no data to hash
            continue
        cfg, protocol = run.definition()
        prepared = Path(cfg.prepared) if cfg.prepared else None
        if prepared is None or not prepared.is_dir():
            continue
        where = (str(prepared.resolve()), tuple(protocol.trained_environments()))
        if where not in hashes:
            hashes[where] = data_of(protocol, load_environments(protocol, prepared))
        kind = build_method(cfg.method.name, cfg.method.params).place_kind
        key = None
        for t in range(len(protocol.steps)):
            trainer = trainer_of_step(run, t + 1)
            trained_on = trainer.step_log().get(t + 1, {})
            if not run.has_step(t + 1) or not trained_on.get("cpu"):
                break  # a step not there, or of an unrecorded machine: not keyed
            machine = numerics_of(trained_on)  # where the step trained (its key's machine)
            key, inputs = step_key(cfg, kind, protocol, t, hashes[where], machine, previous=key)
            if store.has(key):
                continue
            trained_by = {"folder": str(trainer.path.resolve()), "step": t + 1,
                          "kept_from": str(run.path.resolve())}  # fmt: skip
            try:
                added += store.put_file(key, inputs, run.step_path(t + 1), trained_by)
            except ClprError:  # a corrupt checkpoint is not a step to share: train it again
                break
    return added


def _kept_already(store: StepStore, run: RunFolder) -> bool:
    """Every step checkpoint of ``run`` logged its key (a run with a store) and the store has
    each."""
    logged = run.step_log()
    keys = [logged[n].get("step_key") for n in logged if run.has_step(n)]
    return bool(keys) and all(key and store.has(key) for key in keys)

