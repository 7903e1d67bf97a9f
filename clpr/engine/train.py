"""``run_protocol`` / ``resume_protocol`` / ``extend_protocol``: a run folder's life around
``ContinualRun``, one scaffold for the three (``_train``; each says what it does to its folder).

Everything is loaded and checked first (``ContinualRun``'s construction), then the folder is
created and locked (one writer per run folder), trained, and finished (the checkpoint to continue
from removed: the step checkpoints are the record). A data-parallel run writes on rank 0 only;
the other ranks write into a scratch folder removed afterwards.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from clpr.config import RunConfig
from clpr.engine import distributed as ddp
from clpr.engine.extend import plan_extension
from clpr.engine.loop import ContinualRun
from clpr.errors import ClprError
from clpr.io.atomic import refuse_existing
from clpr.protocol import Protocol, check_prepared, prepared_folder
from clpr.run import Checkpoint, RunFolder
from clpr.run.step_store import StepStore


@dataclass(frozen=True)
class _Run:
    """What a run folder trains and how it enters it: its config, protocol and prepared data,
    the checkpoint it starts from (None: the beginning), and what each kind of run does to its
    folder around the training (``create``: a new folder's files; ``begin`` / ``end``: under
    the lock, before and after); ``store``: the store of trained steps it takes from and keeps
    in (``clpr.run.step_store``)."""

    cfg: RunConfig
    protocol: Protocol
    prepared: Path
    start: Checkpoint | None = None
    create: Callable[[RunFolder, bool], None] | None = None
    begin: Callable[[RunFolder], None] = lambda folder: None
    end: Callable[[RunFolder], None] = lambda folder: None
    store: StepStore | None = None


def _train(folder: RunFolder, run: _Run, progress: bool, until_step: int | None) -> np.ndarray:
    """The one scaffold of every run: everything loaded and checked (``ContinualRun``), then the
    folder created (a new run) and locked, trained, and finished."""
    world = ddp.world_from_env()
    with _written_folder(folder, world) as target:
        loop = ContinualRun(run.cfg, run.protocol, run.prepared, target,
                            progress=progress and world.main, resume=run.start,
                            store=run.store)  # fmt: skip
        if run.create is not None:
            ddp.barrier(world)  # every rank checked the folder before rank 0 creates it
            run.create(target, not world.main)
        elif not world.main:  # a resumed run's other ranks write a scratch copy
            RunFolder.create(target.path, run.cfg.model_dump(), run.protocol.model_dump(), True)
        with target.lock() if world.main and run.create is not None else contextlib.nullcontext():
            run.begin(target)
            recall = loop.run(until_step)
            run.end(target)
            return recall


def _refuse_replacing(folder: RunFolder, force: bool) -> None:
    refuse_existing(folder.path, force)
    if force and ddp.world_from_env().main and folder.path.is_dir():
        folder.refuse_if_locked()  # never replace a folder another process is training


def run_protocol(
    cfg: RunConfig,
    protocol: Protocol,
    prepared: Path,
    run_dir: Path,
    force: bool = False,
    progress: bool = True,
    *,
    until_step: int | None = None,
    store: StepStore | None = None,
) -> np.ndarray:
    """``until_step``: stop after that step (1-based); the folder resumes with the next.
    ``store``: take the steps trained already there, keep there the steps trained."""
    prepared, folder = Path(prepared), RunFolder(run_dir)
    check_prepared(protocol, prepared)
    cfg = cfg.model_copy(update={"prepared": str(prepared)})  # recorded: resume needs it
    _refuse_replacing(folder, force)

    def create(target: RunFolder, scratch: bool) -> None:
        RunFolder.create(target.path, cfg.model_dump(), protocol.model_dump(), force or scratch)

    run = _Run(cfg, protocol, prepared, create=create,
               end=lambda target: _finished(target, protocol, until_step), store=store)  # fmt: skip
    return _train(folder, run, progress, until_step)


def resume_protocol(
    run_dir: Path,
    prepared: Path | None = None,
    progress: bool = True,
    *,
    until_step: int | None = None,
    store: StepStore | None = None,
):
    """Continue an interrupted run from its last checkpoint, with its own config and protocol
    (``until_step``, ``store``: as for ``run_protocol``)."""
    folder = RunFolder(run_dir)
    cfg, protocol = folder.definition()
    world = ddp.world_from_env()
    with folder.lock() if world.main else contextlib.nullcontext():  # held until the run ends
        state = folder.load_last()
        if state is None:
            raise ClprError(
                f"{folder}: nothing to resume (finished, or no checkpoint yet: "
                f"start it again with --force)"
            )
        source = prepared_folder(protocol, prepared, cfg.prepared)
        check_prepared(protocol, source)
        end = lambda target: _finished(target, protocol, until_step)  # noqa: E731
        run = _Run(cfg, protocol, source, state, end=end, store=store)
        return _train(folder, run, progress, until_step)


def extend_protocol(
    parent_dir: Path,
    env: str,
    out: Path,
    prepared: Path | None = None,
    force: bool = False,
    progress: bool = True,
) -> np.ndarray:
    """A new run folder ``out``: the finished run ``parent_dir`` and one more step training
    ``env`` (``clpr.engine.extend``). The parent is only read; ``out`` names it (parent.json),
    holds its records of the earlier steps, and resumes like any run."""
    parent, folder = RunFolder(parent_dir), RunFolder(out)
    if folder.path.resolve() == parent.path.resolve():
        raise ClprError(f"{out}: the run being extended; give a new folder")
    _refuse_replacing(folder, force)
    plan = plan_extension(parent, env, prepared, folder.path)

    def create(target: RunFolder, scratch: bool) -> None:
        RunFolder.create(target.path, plan.cfg.model_dump(), plan.protocol.model_dump(),
                         force or scratch)  # fmt: skip
        target.adopt_history(parent, plan.parent["steps"])
        target.write_parent(plan.parent)

    run = _Run(plan.cfg, plan.protocol, Path(plan.cfg.prepared), plan.start, create,
               begin=lambda target: target.save_last(plan.start),  # --resume from its start
               end=lambda target: target.remove_last())  # fmt: skip
    return _train(folder, run, progress, None)


def stops_early(protocol: Protocol, until_step: int | None) -> bool:
    """Whether ``until_step`` stops a run before the protocol's last step."""
    return until_step is not None and until_step < len(protocol.steps)


def _finished(folder: RunFolder, protocol: Protocol, until_step: int | None) -> None:
    """A run that trained its last step no longer needs the checkpoint to continue from (its
    step checkpoints are the record); one stopped earlier keeps it."""
    if not stops_early(protocol, until_step):
        folder.remove_last()


@contextlib.contextmanager
def _written_folder(folder: RunFolder, world: ddp.World):
    """The folder this process writes: the run folder on rank 0, a scratch folder (removed
    afterwards) on the other ranks of a data-parallel run."""
    if world.main:
        yield folder
        return
    scratch = Path(tempfile.mkdtemp(prefix=f"clpr-rank{world.rank}-"))
    try:
        yield RunFolder(scratch)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
