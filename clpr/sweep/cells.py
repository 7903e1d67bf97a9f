"""The cells of a sweep, their state on disk, and the run of one cell (in this process or a
worker process)."""

from __future__ import annotations

import json
import os
import threading
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Optional

from clpr import allocator
from clpr.config import ComponentConfig, RunConfig, load_config
from clpr.engine.step_keys import random_step_one, step_keys
from clpr.errors import ClprError, print_warnings_as_lines
from clpr.methods.base import build_method
from clpr.protocol import load_protocol, prepared_folder
from clpr.results.spec import BackboneEntry, MethodEntry, SweepSpec
from clpr.run import RunFolder
from clpr.sweep.reuse import finished_runs, is_complete, run_key


@dataclass
class Cell:
    method: MethodEntry
    backbone: BackboneEntry
    seed: int
    folder: Path
    config: RunConfig
    reused: bool = False  # a finished run of another folder (``reuse_from``), not trained here
    # the earlier cell that trains this one's first ``shared_steps`` steps: they have this
    # one's step keys (clpr.engine.step_keys), and this cell takes them from the store of
    # trained steps
    source: Optional["Cell"] = None
    shared_steps: int = 0
    # a recorded cell trained again only as far as a later cell needs its steps, here where
    # they are missing (its record stands); None: the whole protocol
    until_step: Optional[int] = None

    @property
    def takes_every_step(self) -> bool:
        """It trains nothing and evaluates its source's steps (a row with KDF's fusion takes
        every step of the row without it)."""
        return self.source is not None and self.shared_steps >= self.total_steps

    @property
    def name(self) -> str:
        return f"{self.backbone.name}/{self.method.slug()}/seed{self.seed}"

    @property
    def protocol(self) -> str:
        """The protocol the cell runs (the sweep's, or its row's own)."""
        return self.config.protocol

    @cached_property  # state() asks on every progress line: read the protocol once
    def total_steps(self) -> int:
        return len(load_protocol(self.protocol).steps)


def _comparable(cfg: RunConfig) -> RunConfig:
    """``prepared`` as the run resolves it (a run records the absolute folder it read)."""
    folder = prepared_folder(load_protocol(cfg.protocol), cfg.prepared)
    return cfg.model_copy(update={"prepared": str(folder.resolve())})


def _finished_elsewhere(spec: SweepSpec) -> dict:
    """The complete runs of ``reuse_from`` by whole config (``run_key``)."""
    whole = {}
    runs = finished_runs([Path(r) for r in spec.reuse_from])
    # a run that trained its steps itself first: its record counts what they cost
    for run in sorted(runs, key=lambda r: bool(r.config.initial_from or r.config.steps_from)):
        whole.setdefault(run_key(_comparable(run.config)), run)
    return whole


def step_keys_of(cfg: RunConfig) -> list[str]:
    """A cell's step keys with the sweep's data and machine standing for themselves: every cell
    of a sweep reads one prepared folder on one machine, so two cells share a key here exactly
    where their runs do."""
    protocol = load_protocol(cfg.protocol)
    data = {name: "the sweep's data" for name in protocol.trained_environments()}
    kind = build_method(cfg.method.name, cfg.method.params).place_kind
    keys = step_keys(cfg, kind, protocol, data, {"machine": "the sweep's"})
    if cfg.memory.policy != "random":  # it can also take a random draw's step 1
        keys.append(random_step_one(keys[0][1]))
    return [key for key, _ in keys]


def _row_configs(spec: SweepSpec) -> dict[int, RunConfig]:
    """Each row's base config (by ``id`` of its entry): the sweep's, its protocol, overrides."""
    bases = {}
    for m in spec.methods:
        overrides = [f"protocol={m.protocol or spec.protocol}", *spec.overrides, *m.overrides]
        bases[id(m)] = load_config(spec.config_path(), overrides)
        if m.protocol:  # one prepared folder serves the whole sweep
            _same_data(spec, m)
    return bases


def _same_data(spec: SweepSpec, row: MethodEntry) -> None:
    ours, theirs = load_protocol(spec.protocol), load_protocol(row.protocol)
    if ours.prepared != theirs.prepared:
        raise ClprError(
            f"sweep '{spec.name}': row '{row.title()}' has protocol '{row.protocol}', which reads "
            f"other prepared data than '{spec.protocol}'"
        )


def _seed_and_row(spec: SweepSpec) -> list[tuple[int, MethodEntry]]:
    """One backbone's (seed, row) pairs in the order its cells run (``spec.order``)."""
    if spec.order == "row":
        return [(seed, method) for method in spec.methods for seed in spec.seeds]
    return [(seed, method) for seed in spec.seeds for method in spec.methods]


def build_cells(spec: SweepSpec, out: Path) -> list[Cell]:
    """Cells in the sweep file's order (backbone, then seed and row as ``spec.order`` says).
    A cell whose first step keys an earlier cell has takes those steps from the store once
    that cell trained them (``source``, ``shared_steps``). With ``spec.reuse_from``, a cell
    equal to a finished run there is that run."""
    bases = _row_configs(spec)
    whole = _finished_elsewhere(spec) if spec.reuse_from else {}
    cells, producers = [], {}
    for backbone in spec.backbones:
        for seed, method in _seed_and_row(spec):
            cfg = bases[id(method)].model_copy(deep=True)
            cfg.seed = seed
            cfg.backbone = ComponentConfig(name=backbone.name, params=backbone.params)
            cfg.method = ComponentConfig(name=method.name, params=method.params)
            if spec.prepared:
                cfg.prepared = spec.prepared
            folder = out / backbone.name / method.slug() / f"seed{seed}"
            cell = Cell(method, backbone, seed, folder, cfg)
            found = whole.get(run_key(_comparable(cfg))) if whole and not folder.exists() else None
            if found is not None:  # the same run, finished elsewhere
                cell.folder, cell.reused = found.folder, True
            if spec.share_initial:
                _find_source(cell, producers)
            cells.append(cell)
    return cells  # the file's order: a cell comes after the cells it takes steps from


def _find_source(cell: Cell, producers: dict[str, Cell]) -> None:
    """``cell``'s source among the earlier cells (``producers``: the first cell with each
    key): the one with the most of its first steps; then its own keys added. Keys chain on the
    step before, so the steps two cells share are always their first ones."""
    keys = step_keys_of(cell.config)
    steps, drawn = (keys[:-1], keys[-1]) if len(keys) > cell.total_steps else (keys, None)
    if not cell.reused:
        shared = 0
        while shared < len(steps) and steps[shared] in producers:
            shared += 1
        if shared:
            cell.source, cell.shared_steps = producers[steps[shared - 1]], shared
        elif drawn in producers:  # a random draw's step 1, which its policy chooses again from
            cell.source, cell.shared_steps = producers[drawn], 1
    for key in steps:
        producers.setdefault(key, cell)


def steps_text(n: int) -> str:
    """``step 1`` or ``steps 1-3``."""
    return "step 1" if n == 1 else f"steps 1-{n}"


def what_it_takes(cell: Cell) -> str:
    """What a cell takes from its source, in words."""
    return "every step" if cell.takes_every_step else steps_text(cell.shared_steps)


def refuse_changed_cells(spec: SweepSpec, cells: list[Cell]) -> None:
    """A cell folder trained with another config than the sweep file now gives that cell (the
    file edited between sessions, e.g. a schedule) would continue, or be recorded, as the old
    experiment under the new row: refused in one line naming the folder and the first key."""
    for cell in cells:
        if cell.reused or not (cell.folder / RunFolder.CONFIG).is_file():
            continue
        # the config alone: a run killed while its folder was being made may lack the rest
        recorded = load_config(cell.folder / RunFolder.CONFIG)
        theirs = json.loads(run_key(_comparable(recorded)))
        ours = json.loads(run_key(_comparable(cell.config)))
        if theirs != ours:
            key, here, there = _first_difference(theirs, ours)
            raise ClprError(
                f"{cell.folder}: trained with another config than sweep '{spec.name}' gives "
                f"this cell ({key}: {here} there, {there} in the sweep file); move the folder "
                f"away or restore the sweep file"
            )


def _first_difference(a, b, prefix: str = ""):
    """(dotted key, a's value, b's value) of the first key where two config dicts differ."""
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            found = _first_difference(x, y, f"{prefix}{key}.")
            if found:
                return found
        elif x != y:
            return f"{prefix}{key}", x, y
    return None


def state(cell: Cell) -> str:
    """``done`` (every step of its protocol recorded and checkpointed), ``partial`` or
    ``todo``."""
    if not cell.folder.exists():
        return "todo"
    return "done" if is_complete(cell.folder, cell.total_steps) else "partial"


def can_start(cell: Cell) -> bool:
    """A cell that takes no steps, or one whose source has them on disk."""
    return cell.source is None or source_has_them(cell)


def source_has_them(cell: Cell) -> bool:
    """The steps ``cell`` takes are in its source's folder (every step: its source finished,
    evaluations included)."""
    source = cell.source
    if cell.takes_every_step:
        return is_complete(source.folder, source.total_steps)
    return RunFolder(source.folder).has_step(cell.shared_steps)


def is_run_folder(folder: Path) -> bool:
    """Everything in it is what a run writes (a run killed while being created included)."""
    return RunFolder(folder).holds_only_run_entries()


def run_cell(
    config: dict, protocol: str, prepared: str, folder: str, threads: int, progress: bool,
    *, parent: int | None = None, processes: int = 1, until_step: int | None = None,
    store: str | None = None,
):  # fmt: skip
    """One cell, from plain data (picklable for a worker process); ``store``: the store of
    trained steps it takes from and keeps in. An interrupted cell continues
    from its last checkpoint (same result as uninterrupted); one killed before its first
    checkpoint starts again. ``parent``: the sweep process of a worker, which stops when that
    process is gone. ``processes`` > 1: data parallel, ``torchrun`` with that many processes
    (one GPU each of those this process sees). ``until_step``: stop after that step."""
    import torch

    allocator.tune()  # a spawned worker did not go through the CLI's main
    if parent is not None:
        exit_with_parent(parent)
    from clpr.engine.train import resume_protocol, run_protocol
    from clpr.protocol import load_protocol

    if threads > 0:
        torch.set_num_threads(threads)
    print_warnings_as_lines()  # a worker process did not go through the CLI's main
    from clpr.run.step_store import StepStore

    run = RunFolder(folder)
    if processes > 1:
        return run_data_parallel(config, protocol, prepared, run, threads, processes,
                                 until_step=until_step, store=store)  # fmt: skip
    steps = StepStore(store) if store else None
    if run.is_run() and run.last_path.is_file():
        resume_protocol(run.path, Path(prepared), progress=progress, until_step=until_step,
                        store=steps)  # fmt: skip
        return str(run.path)
    cfg = RunConfig.model_validate(config)
    run_protocol(cfg, load_protocol(protocol), Path(prepared), run.path, force=True,
                 progress=progress, until_step=until_step, store=steps)  # fmt: skip
    return str(run.path)


def exit_with_parent(parent: int, poll_s: float = 2.0) -> None:
    """End this process soon after process ``parent`` has gone (killed, even with SIGKILL):
    a sweep's worker must not train on unseen, holding its cell's folder lock; the cell continues
    from its last checkpoint when the sweep runs again (every file it writes is atomic)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(143)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def run_data_parallel(
    config, protocol, prepared, run: RunFolder, threads: int, processes: int, *,
    until_step: int | None = None, store: str | None = None,
):  # fmt: skip
    """One cell trained by ``processes`` data-parallel processes (``torchrun``, as
    docs/scale-out.md starts them by hand), resumed when its folder has a checkpoint."""
    import subprocess
    import sys
    import tempfile

    import yaml

    launcher = [sys.executable, "-m", "torch.distributed.run", "--standalone",
                f"--nproc_per_node={processes}", "-m", "clpr.cli", "train"]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": str(max(threads, 1))}
    with tempfile.TemporaryDirectory(prefix="clpr-cell-") as tmp:
        if run.is_run() and run.last_path.is_file():
            cmd = [*launcher, "--resume", str(run.path), "--prepared", str(prepared)]
        else:
            path = Path(tmp) / "config.yaml"
            path.write_text(yaml.safe_dump(config, sort_keys=False))
            cmd = [*launcher, "--config", str(path), "--protocol", protocol, "--prepared",
                   str(prepared), "--out", str(run.path), "--force"]  # fmt: skip
        if until_step is not None:
            cmd += ["--until-step", str(until_step)]
        if store is not None:
            cmd += ["--store", str(store)]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        errors = [line for line in done.stderr.splitlines() if line.startswith("error: ")]
        lines = errors or done.stderr.strip().splitlines() or ["?"]
        why = lines[-1].removeprefix("error: ")
        raise ClprError(f"{run.path}: {processes} data-parallel processes failed: {why}")
    return str(run.path)
