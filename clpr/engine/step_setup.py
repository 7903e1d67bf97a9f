"""A step's set-up before its first epoch: the teacher, the mixed data and sampler, the method's
``before_step``, the optimizer; and, for a run resumed inside the step, everything restored to
its checkpoint (here and nowhere else)."""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import numpy as np
import torch

from clpr.data.records import TrainingSet
from clpr.engine import footprint
from clpr.engine.state import set_rng_state
from clpr.methods.base import StepContext, freeze_as_teacher
from clpr.protocol import Step as ProtocolStep
from clpr.run import Checkpoint
from clpr.training.batches import PairBatchSampler
from clpr.training.memory import ReplayMemory
from clpr.training.mixing import batch_source, step_data


@dataclass
class Step:
    """One protocol step as it trains: its data, sampler, optimizer and the read-only context
    the method hooks see (``context(epoch)``)."""

    t: int
    spec: ProtocolStep
    data: TrainingSet
    clouds: np.ndarray
    n_new: int  # items of the step's own environments; memory items follow
    sampler: PairBatchSampler
    optimizer: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.LRScheduler
    epochs: int
    first_epoch: int
    base: StepContext  # the context at epoch 0

    @property
    def data_sizes(self) -> dict[str, int]:
        """What the step trained on: its environments' training scans and the replayed memory
        clouds mixed in (0 for a method that does not replay)."""
        return {"train_scans": self.n_new, "memory_clouds": int(len(self.clouds) - self.n_new)}

    def context(self, epoch: int) -> StepContext:
        return dataclasses.replace(self.base, epoch=epoch)

    @property
    def label(self) -> str:
        return "+".join(self.spec.train)


def begin_step(run, t: int, mid_step: Checkpoint | None) -> Step:
    """Step ``t`` of ``run`` (a ``ContinualRun``) ready for its first epoch; with ``mid_step``
    (a checkpoint inside this step: ``run.model`` holds its weights already) restored to it.
    Sets ``run.teacher`` (the frozen previous model, eval mode unless teacher.mode says train)."""
    cfg, spec = run.cfg, run.protocol.steps[t]
    if t > 0:
        run.teacher = copy.deepcopy(run.model)
        if mid_step is not None:
            run.teacher.load_state_dict(mid_step.teacher)
        freeze_as_teacher(run.teacher, cfg.teacher.mode)
    epochs, milestones = cfg.optim.schedule(t)
    # epochs after the step's own (a method consolidating what it learnt, e.g. kdf-compact);
    # the hooks' context keeps ``epochs`` = the step's own, so they can tell the two apart
    extra = run.method.consolidation_epochs(t) if t > 0 else 0
    replayed = run.memory if run.method.uses_memory() else ReplayMemory(0)
    data, clouds, _ = step_data(run.envs, spec.train, replayed)
    n_new = sum(len(run.envs[n].train) for n in spec.train)
    _check_footprint(run, t, clouds)  # before hours of training, not when batch.max is hit
    sampler = PairBatchSampler(data, cfg.batch.initial, run.rng, n_new, run.memory_share)
    base = _context(run, t, epochs, data, replayed)
    run.method.before_step(base)  # may create modules the optimizer must see
    params = list(run.model.parameters())
    params += [p for m in run.method.trainable_modules() for p in m.parameters()]
    optimizer = torch.optim.Adam(params, lr=cfg.optim.lr, weight_decay=cfg.optim.weight_decay)
    scheduler = torch.optim.lr_scheduler.MultiStepLR(optimizer, milestones, cfg.optim.gamma)
    total = epochs + extra
    step = Step(t, spec, data, clouds, n_new, sampler, optimizer, scheduler, total, 0, base)
    if mid_step is not None:
        _restore_mid_step(run, step, mid_step)
    return step


def _context(run, t: int, epochs: int, data, replayed: ReplayMemory) -> StepContext:
    cfg, spec = run.cfg, run.protocol.steps[t]
    past = run.protocol.steps[t - 1].train if t > 0 else []
    return StepContext(
        t,
        tuple(spec.train),
        run.model,
        run.teacher,
        run.device,
        0,
        epochs,
        memory_batches=batch_source(run.envs, [], replayed, cfg.batch.initial, run.rng, run.device),
        place_loss=run.loss_fn,
        data=data,
        steps=len(run.protocol.steps),
        past_batches=batch_source(
            run.envs, past, ReplayMemory(0), cfg.batch.initial, run.rng, run.device
        ),
        teacher_mode=cfg.teacher.mode,
        sample=torch.from_numpy(run.envs[spec.train[0]].clouds[:2]).to(run.device),
    )


def _restore_mid_step(run, step: Step, state: Checkpoint) -> None:
    step.optimizer.load_state_dict(state.optimizer)
    step.scheduler.load_state_dict(state.scheduler)
    # never above the cap (a run may be resumed with a lowered batch.max)
    step.sampler.batch_size = min(state.batch_size, run.cfg.batch.max)
    run.method.load_state_dict(state.method)
    set_rng_state(state.rng, run.rng, run.generator)
    step.first_epoch = state.epoch


def _check_footprint(run, t: int, clouds: np.ndarray) -> None:
    """Warn if batch expansion up to ``batch.max`` cannot fit in memory, measured on the step's
    own clouds (sparse backbones keep more for denser scans). Every rank measures (synchronised
    batch norm needs them all); the main one warns."""
    probe = torch.from_numpy(clouds[: footprint.PROBE_CLOUDS]).to(run.device)
    per_cloud = footprint.saved_bytes_per_cloud(run.model, probe)
    if run.world.main:
        label = f"step {t + 1} ({'+'.join(run.protocol.steps[t].train)})"
        cfg = run.cfg
        footprint.warn_if_cannot_fit(
            label, per_cloud, cfg.batch.max, cfg.batch.split, run.world.size, run.device
        )
