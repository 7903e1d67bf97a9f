"""``run_protocol`` / ``resume_protocol``: a run folder's life around ``ContinualRun``.

Everything is loaded and checked first (``ContinualRun``'s construction), then the folder is
created and locked (one writer per run folder), trained, and finished (the checkpoint to continue
from removed: the step checkpoints are the record). A data-parallel run writes on rank 0 only;
the other ranks write into a scratch folder removed afterwards.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path

import numpy as np

from clpr.config import RunConfig
from clpr.engine import distributed as ddp
from clpr.engine.extend import plan_extension
from clpr.engine.loop import ContinualRun
from clpr.errors import ClprError
from clpr.io.atomic import refuse_existing
from clpr.protocol import Protocol, check_prepared, prepared_folder
from clpr.run import RunFolder


def run_protocol(
    cfg: RunConfig,
    protocol: Protocol,
    prepared: Path,
    run_dir: Path,
    force: bool = False,
    progress: bool = True,
    *,
    until_step: int | None = None,
) -> np.ndarray:
    """``until_step``: stop after that step (1-based); the folder resumes with the next."""
    prepared, folder = Path(prepared), RunFolder(run_dir)
    check_prepared(protocol, prepared)
    cfg = cfg.model_copy(update={"prepared": str(prepared)})  # recorded: resume needs it
    refuse_existing(folder.path, force)
    world = ddp.world_from_env()
    if force and world.main and folder.path.is_dir():
        folder.refuse_if_locked()  # never replace a folder another process is training
    with _written_folder(folder, world) as target:
        run = ContinualRun(cfg, protocol, prepared, target, progress=progress and world.main)
        ddp.barrier(world)  # every rank checked run_dir before rank 0 creates it
        RunFolder.create(target.path, cfg.model_dump(), protocol.model_dump(),
                         force or not world.main)  # fmt: skip
        with target.lock() if world.main else contextlib.nullcontext():
            recall = run.run(until_step)
            _finished(target, protocol, until_step)
            return recall


def resume_protocol(
    run_dir: Path,
    prepared: Path | None = None,
    progress: bool = True,
    *,
    until_step: int | None = None,
):
    """Continue an interrupted run from its last checkpoint, with its own config and protocol
    (``until_step``: as for ``run_protocol``)."""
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
        with _written_folder(folder, world) as target:
            if not world.main:
                RunFolder.create(target.path, cfg.model_dump(), protocol.model_dump(), True)
            run = ContinualRun(cfg, protocol, source, target, progress=progress and world.main,
                               resume=state)  # fmt: skip
            recall = run.run(until_step)
            _finished(target, protocol, until_step)
            return recall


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
    refuse_existing(folder.path, force)
    plan = plan_extension(parent, env, prepared, folder.path)
    world = ddp.world_from_env()
    if force and world.main and folder.path.is_dir():
        folder.refuse_if_locked()
    with _written_folder(folder, world) as target:
        run = ContinualRun(plan.cfg, plan.protocol, Path(plan.cfg.prepared), target,
                           progress=progress and world.main, resume=plan.start)  # fmt: skip
        ddp.barrier(world)
        RunFolder.create(target.path, plan.cfg.model_dump(), plan.protocol.model_dump(),
                         force or not world.main)  # fmt: skip
        target.adopt_history(parent, plan.parent["steps"])
        target.write_parent(plan.parent)
        with target.lock() if world.main else contextlib.nullcontext():
            target.save_last(plan.start)  # --resume works from the new step's first epoch
            recall = run.run()
            target.remove_last()
            return recall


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
