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
from clpr.config import ComponentConfig, RunConfig, load_config, step_one_config
from clpr.engine.twin import training_key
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
    leader: Optional["Cell"] = None  # the cell whose step 1 this one starts from
    reused: bool = False  # a finished run of another folder (``--reuse-from``), not trained here
    # the cell (or a finished run elsewhere) that trains what this one would and whose steps
    # it takes, evaluating them with its own method (``steps_from``: a row with KDF's fusion)
    twin: Optional["Cell"] = None
    # a recorded leader whose folder is not on this machine: it trains its step 1 again, for
    # the cells that start from it, and nothing more (its record stands)
    only_step_one: bool = False

    @property
    def until_step(self) -> int | None:
        return 1 if self.only_step_one else None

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


def _reusable(spec: SweepSpec):
    """(finished runs by whole config, by what they trained, and by step-1 config and loss
    kind) of ``reuse_from``."""
    whole, trained, first = {}, {}, {}
    runs = finished_runs([Path(r) for r in spec.reuse_from])
    # a run that trained its step 1 itself first: its step_1.pt holds its own method's state
    for run in sorted(runs, key=lambda r: r.config.initial_from is not None):
        cfg = _comparable(run.config)
        if run.complete:
            whole.setdefault(run_key(cfg), run)
            if run.config.steps_from is None:  # a run that trained its later steps itself
                trained.setdefault(training_key(cfg), run)
        if cfg.memory.policy == "random":  # a random draw every policy can redo
            first.setdefault((step_one_config(cfg), run.place_kind), run)
    return whole, trained, first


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
    """Cells in the sweep file's order (backbone, then seed and row as ``spec.order`` says); a
    leader (the cell that trains a step 1) is the first cell of its step 1, so it comes before
    the cells that share it. With
    ``spec.reuse_from``, a cell equal to a finished run there is that run, and a step 1 trained
    there is not trained again. A cell that trains what an earlier cell (or a finished run
    there) trains, differing only in evaluation-only parameters, takes that twin's steps."""
    bases = _row_configs(spec)
    whole, trained, first = _reusable(spec) if spec.reuse_from else ({}, {}, {})
    cells, leaders, trainers = [], {}, {}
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
            kind = build_method(method.name, method.params).place_kind
            key = (step_one_config(cfg), kind)
            if cfg.memory.policy != "random" and key not in leaders:
                # its step 1 ends with its own memory choice: a leader only for its policy
                # (a random-policy step 1 serves every policy, see load_initial)
                key += (cfg.memory.policy, json.dumps(cfg.memory.policy_params, sort_keys=True))
            if whole or first:
                same = _comparable(cfg)
                found = whole.get(run_key(same)) if not folder.exists() else None
                if found is not None:  # the same run, finished elsewhere
                    cell.folder, cell.reused = found.folder, True
                    cells.append(cell)
                    leaders.setdefault(key, cell)
                    if found.config.steps_from is None:
                        trainers.setdefault(training_key(cfg), cell)
                    continue
                source = first.get((step_one_config(same), kind))
                if spec.share_initial and key not in leaders and source is not None:
                    # a step 1 trained by another sweep
                    leaders[key] = Cell(method, backbone, seed, source.folder, source.config)
            twin = _twin(cell, trainers, trained)
            if twin is not None:  # evaluates the twin's steps: trains no step 1 of its own
                cell.twin, cell.config.steps_from = twin, str(twin.folder)
            elif spec.share_initial and key in leaders:
                cell.leader = leaders[key]
                cell.config.initial_from = str(cell.leader.folder)
            else:
                leaders[key] = cell
            if twin is None:
                trainers.setdefault(training_key(cfg), cell)
            cells.append(cell)
    return cells  # the file's order: a leader is the first cell of its step 1, so it comes first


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


def _twin(cell: Cell, trainers: dict, trained: dict) -> Optional[Cell]:
    """The earlier cell of this sweep, else the finished run of ``reuse_from``, that trains
    what ``cell`` would."""
    key = training_key(cell.config)
    if key in trainers:
        return trainers[key]
    run = trained.get(key)
    if run is None:
        return None
    return Cell(cell.method, cell.backbone, cell.seed, run.folder, run.config, reused=True)


def state(cell: Cell) -> str:
    """``done`` (every step of its protocol recorded and checkpointed), ``partial`` or
    ``todo``."""
    if not cell.folder.exists():
        return "todo"
    return "done" if is_complete(cell.folder, cell.total_steps) else "partial"


def can_start(cell: Cell) -> bool:
    """A leader, or a cell whose leader has checkpointed step 1; a twin's once it finished."""
    if cell.twin is not None:
        return is_complete(cell.twin.folder, cell.twin.total_steps)
    return cell.leader is None or RunFolder(cell.leader.folder).has_step(1)


def waits_for(cell: Cell) -> Optional[Cell]:
    """The cell whose output ``cell`` starts from: its twin (every step) or its leader (step 1)."""
    return cell.twin or cell.leader


def is_run_folder(folder: Path) -> bool:
    """Everything in it is what a run writes (a run killed while being created included)."""
    return RunFolder(folder).holds_only_run_entries()


def run_cell(
    config: dict, protocol: str, prepared: str, folder: str, threads: int, progress: bool,
    *, parent: int | None = None, processes: int = 1, until_step: int | None = None,
):  # fmt: skip
    """One cell, from plain data (picklable for a worker process). An interrupted cell continues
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
    run = RunFolder(folder)
    if processes > 1:
        return run_data_parallel(config, protocol, prepared, run, threads, processes,
                                 until_step=until_step)  # fmt: skip
    if run.is_run() and run.last_path.is_file():
        resume_protocol(run.path, Path(prepared), progress=progress, until_step=until_step)
        return str(run.path)
    cfg = RunConfig.model_validate(config)
    run_protocol(cfg, load_protocol(protocol), Path(prepared), run.path, force=True,
                 progress=progress, until_step=until_step)  # fmt: skip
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
    until_step: int | None = None,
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
        done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        errors = [line for line in done.stderr.splitlines() if line.startswith("error: ")]
        lines = errors or done.stderr.strip().splitlines() or ["?"]
        why = lines[-1].removeprefix("error: ")
        raise ClprError(f"{run.path}: {processes} data-parallel processes failed: {why}")
    return str(run.path)
