"""A ``ContinualRun``'s whole state as a ``Checkpoint`` and back: what the run writes after each
step and every ``checkpoint.every_epochs`` epochs, and what a resumed or a taken step restores."""

from __future__ import annotations

import copy

import numpy as np

from clpr.engine.state import rng_state, set_rng_state
from clpr.errors import ClprError
from clpr.methods.base import freeze_as_teacher
from clpr.run import Checkpoint


def checkpoint_of(run, next_step: int, epoch: int = 0, step=None) -> Checkpoint:
    """``epoch`` == 0: the state at the start of step ``next_step``; otherwise after ``epoch``
    epochs of it (then with ``step``'s optimizer, scheduler, batch size and the teacher)."""
    mid = epoch > 0 and step is not None
    return Checkpoint(
        next_step=next_step,
        epoch=epoch,
        backbone=run.cfg.backbone.model_dump(),
        place_kind=run.method.place_kind,
        model=run.model.state_dict(),
        method=run.method.state_dict(),
        memory=run.memory.state_dict(),
        rng=rng_state(run.rng, run.generator),
        recall=run.recall.tolist(),
        recall_at_1pct=run.recall_pct.tolist(),
        global_epoch=run.global_epoch,
        teacher=teacher_state(run) if mid else None,
        optimizer=step.optimizer.state_dict() if mid else None,
        scheduler=step.scheduler.state_dict() if mid else None,
        batch_size=step.sampler.batch_size if mid else None,
    )


def teacher_state(run) -> dict | None:
    return run.teacher.state_dict() if run.teacher is not None else None


def restore(run, state: Checkpoint) -> tuple[int, Checkpoint | None]:
    """The run-level state of a checkpoint to continue from; returns (step to continue, the
    checkpoint when it is inside that step, for ``step_setup.begin_step``)."""
    if state.backbone_name != run.cfg.backbone.name:
        raise ClprError(
            f"{run.folder}: checkpoint of backbone '{state.backbone_name}', "
            f"config says '{run.cfg.backbone.name}'"
        )
    run.model.load_state_dict(state.model)
    run.memory.load_state_dict(state.memory)
    run.recall = np.array(state.recall, dtype=float)
    run.recall_pct = np.array(state.recall_at_1pct, dtype=float)
    run.global_epoch = state.global_epoch
    if state.epoch == 0:  # at a step boundary
        run.method.load_state_dict(state.method)
        set_rng_state(state.rng, run.rng, run.generator)
        return state.next_step, None
    return state.next_step, state


def take(run, t: int, state: Checkpoint) -> None:
    """The state after step ``t`` from a checkpoint of it trained elsewhere (the model and the
    teacher it ended with, its memory, method state and random state; epochs count from the
    start of the protocol)."""
    if t > 0:
        run.teacher = copy.deepcopy(run.model)
        run.teacher.load_state_dict(state.teacher)
        freeze_as_teacher(run.teacher, run.cfg.teacher.mode)
    run.model.load_state_dict(state.model)
    run.memory.load_state_dict(state.memory)
    run.method.load_state_dict(state.method)
    set_rng_state(state.rng, run.rng, run.generator)
    run.global_epoch = state.global_epoch
