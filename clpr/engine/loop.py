"""``ContinualRun``: train a protocol step by step, replay memory mixed in, evaluate each step.

Meant to be read top to bottom: the order of hooks, the single backward/step, batch expansion,
memory update, evaluation and checkpointing are all here. A checkpoint (``clpr.run.Checkpoint``)
is written after every ``checkpoint.every_epochs`` epochs and every step with everything needed
to continue exactly: a resumed run ends with the same recall matrix as an uninterrupted one.
The run folder's life (created, locked, finished) is ``clpr.engine.train``'s.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from clpr import machine
from clpr.config import RunConfig, resolve_device
from clpr.data.records import TrainingSet
from clpr.engine import curve, footprint
from clpr.engine import distributed as ddp
from clpr.engine import split as split_pass
from clpr.engine.descriptors import DescriptorCache
from clpr.engine.environments import load_environments
from clpr.engine.evaluation import Evaluation
from clpr.engine.guards import check_terms, check_weights
from clpr.engine.initial import load_initial
from clpr.engine.memory_update import MemoryUpdater
from clpr.engine.state import logged_rows, rng_state, set_rng_state
from clpr.engine.twin import twin_source
from clpr.errors import ClprError
from clpr.losses.triplet import TripletLoss
from clpr.methods.base import StepContext, build_method, freeze_as_teacher
from clpr.models.build import build_backbone
from clpr.models.precision import precision_name, resolve_precision, set_precision
from clpr.protocol import Protocol
from clpr.protocol import Step as ProtocolStep
from clpr.run import Checkpoint, RunFolder
from clpr.run.folder import current_versions
from clpr.run.retrieval import record_from
from clpr.training.augment import AugmentConfig
from clpr.training.batches import PairBatchSampler, make_batch
from clpr.training.memory import ReplayMemory
from clpr.training.memory_policies import build_policy
from clpr.training.mixing import batch_source, step_data


def _memory_policy(cfg: RunConfig):
    try:
        return build_policy(cfg.memory.policy, cfg.memory.policy_params)
    except ClprError as exc:
        raise ClprError(f"config key 'memory.policy': {exc}") from None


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


class ContinualRun:
    """Everything is loaded and checked on construction, before the run folder exists (bad
    input leaves no output). ``resume``: the checkpoint to continue from."""

    def __init__(
        self,
        cfg: RunConfig,
        protocol: Protocol,
        prepared: Path,
        folder: RunFolder | Path,
        *,
        progress: bool = True,
        resume: Checkpoint | None = None,
    ) -> None:
        self.cfg, self.protocol, self.progress = cfg, protocol, progress
        self.folder = folder if isinstance(folder, RunFolder) else RunFolder(folder)
        self.resume = resume
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.world = ddp.world_from_env()
        self.device = self._device()
        ddp.setup(self.world, self.device)
        self.envs = load_environments(protocol, prepared)
        model = build_backbone(cfg.backbone.name, **cfg.backbone.params)
        self.model = ddp.convert_batch_norm(model).to(self.device)
        set_precision(self.model, resolve_precision(cfg.precision, self.device))
        self.train_model = ddp.wrap(self.model, self.world, self.device)
        self.method = build_method(cfg.method.name, cfg.method.params)
        self.method.check_protocol(len(protocol.steps))
        self.memory_share = self._memory_share()
        # The memory is kept for every method (so runs can share step 1), mixed in only for
        # those that use it.
        self.memory = ReplayMemory(cfg.memory.pairs)
        self.loss_fn = TripletLoss(cfg.loss.margin, cfg.loss.swap, cfg.loss.mining)
        self.augment = AugmentConfig(**cfg.augment.model_dump())
        self.memory_updater = MemoryUpdater(
            _memory_policy(cfg), cfg.seed, self.augment, cfg.eval.batch
        )
        self.evaluation = Evaluation(self.method, self.device, cfg.eval.batch, self.world)
        self.names = protocol.evaluated_environments()
        self.recall = np.full((len(protocol.steps), len(self.names)), np.nan)
        self.recall_pct = self.recall.copy()
        self.teacher = None
        self.descriptors = DescriptorCache()
        self.global_epoch = 0
        # steps_from: every step taken from a run that trained what this one would
        self.twin = twin_source(cfg, len(protocol.steps)) if cfg.steps_from else None
        self.initial = self._initial()
        self.log = self.curve = None
        self.step_sizes: dict | None = None  # the trained step's data sizes, for its step log

    def _device(self) -> torch.device:
        device = resolve_device(self.cfg.device)
        if self.world.distributed and device.type == "cuda":  # one GPU per process
            device = torch.device("cuda", self.world.local_rank)
        if self.world.distributed and self.cfg.batch.split:
            raise ClprError(
                "config key 'batch.split': chunked backbone passes are not supported with "
                "data-parallel training (each rank already holds only its shard); set it to 0"
            )
        return device

    def _memory_share(self):
        cfg = self.cfg
        share = cfg.memory.share if cfg.memory.share is not None else self.method.memory_share
        if share and cfg.memory.pairs == 0 and len(self.protocol.steps) > 1:
            raise ClprError(
                f"config key 'memory.pairs': method '{cfg.method.name}' needs the replay memory "
                f"(a share of every batch comes from it); got 0"
            )
        return share

    def _initial(self) -> Checkpoint | None:
        """``initial_from``'s step 1, when this run is to take it (not yet past its start)."""
        at_start = self.resume is None or (self.resume.next_step == 0 and self.resume.epoch == 0)
        if self.cfg.initial_from and at_start:
            return load_initial(self.cfg, self.method.place_kind)
        return None

    # -- the protocol ------------------------------------------------------------------------
    def run(self, until_step: int | None = None) -> np.ndarray:
        """Train (or take) the protocol's steps; ``until_step``: stop after that step (1-based),
        its checkpoints written as for an interruption, so that the run resumes with the next."""
        resume = self.resume
        first_step, mid_step = self._restore(resume) if resume is not None else (0, None)
        resumed_at = None if resume is None else (self.global_epoch, first_step)
        self.log = self.folder.scalar_log(logged_rows(resume), resumed_at)
        if self.cfg.eval.curve_every and self.world.main:
            self.curve = self.folder.curve_log(logged_rows(resume))
        if resume is None:  # so that a run killed in its first epoch can be resumed too
            self.folder.save_last(self._checkpoint(0))
        try:
            last = len(self.protocol.steps)
            for t in range(first_step, last if until_step is None else min(until_step, last)):
                self.eval_seconds = self.step_sizes = None
                if self.twin is not None:
                    self._take_step(t, self.twin.load_step(t + 1))
                elif t == 0 and self.initial is not None:
                    self._take_initial(self.initial)
                else:
                    self._train_step(t, mid_step if t == first_step else None)
                self._finish_step(t)
        finally:
            self.log.close()
        return self.recall

    def _train_step(self, t: int, mid_step: Checkpoint | None) -> None:
        step = self._begin_step(t, mid_step)
        for epoch in range(step.first_epoch, step.epochs):
            self._epoch(step, epoch)
        self.memory_updater.after_step(
            self.memory, step.spec.train, self.envs, self.model, self.device, t, rng=self.rng
        )
        self.step_sizes = step.data_sizes
        self._evaluate_step(t, step.epochs)

    def _evaluate_step(self, t: int, epochs: int) -> None:
        """Recall of the step's model on the environments the step evaluates (its curve's last
        point at ``epochs``); this step's model is then the next step's teacher."""
        start = time.perf_counter()
        for name in self.protocol.steps[t].evaluate:
            k = self.names.index(name)
            self.recall[t, k], self.recall_pct[t, k] = self.evaluation.environment(
                self.model, self.teacher, self.envs[name], self.descriptors,
                self._outcome_writer(t, name),
            )  # fmt: skip
        self.eval_seconds = round(time.perf_counter() - start, 2)
        if self.cfg.eval.curve_every:  # the step's end is its curve's last point
            chosen = curve.curve_environments(self.protocol, t, self.cfg.eval.curve_environments)
            row = {e: self.recall[t, self.names.index(e)] for e in chosen}
            self._write_curve(t, epochs, row)
        self.descriptors.advance()  # this step's model is the next step's teacher

    def _take_step(self, t: int, state: Checkpoint) -> None:
        """Step ``t`` from ``steps_from``'s checkpoint of it (the model and teacher it ended
        with, its memory, method state and random state), evaluated with this run's method."""
        if t > 0:
            self.teacher = copy.deepcopy(self.model)
            self.teacher.load_state_dict(state.teacher)
            freeze_as_teacher(self.teacher, self.cfg.teacher.mode)
        self.model.load_state_dict(state.model)
        self.memory.load_state_dict(state.memory)
        self.method.load_state_dict(state.method)
        set_rng_state(state.rng, self.rng, self.generator)
        self.global_epoch = state.global_epoch
        epochs = self.cfg.optim.schedule(t)[0]
        self._evaluate_step(t, epochs + (self.method.consolidation_epochs(t) if t > 0 else 0))

    def _curve_point(self, step: Step, epoch: int) -> None:
        """Recall@1 within the step (``eval.curve_every``). The descriptor cache records only
        each step's final descriptors; it answers for the frozen teacher here."""
        chosen = curve.curve_environments(self.protocol, step.t, self.cfg.eval.curve_environments)
        row = {
            e: self.evaluation.environment(
                self.model, self.teacher, self.envs[e], self.descriptors, remember=False
            )[0]
            for e in chosen
        }
        self._write_curve(step.t, epoch + 1, row)

    def _write_curve(self, t: int, epoch: int, row: dict[str, float]) -> None:
        if self.curve is not None:
            self.curve.write(t + 1, epoch, self.global_epoch, row)
            self.log.curve(row, self.global_epoch)

    def _outcome_writer(self, t: int, env: str):
        """Saves each evaluation set's query outcomes (the retrieval maps) on the main rank."""
        if not self.world.main:
            return None

        def record(eval_set, root, result, outcomes):
            rec = record_from(eval_set, outcomes, root, result.recall_at_1, t + 1)
            rec.meta["env"] = env  # the protocol's environment the set belongs to
            self.folder.write_retrieval(rec)

        return record

    def _epoch(self, step: Step, epoch: int) -> None:
        """One pass over the step's data, its scalars logged, then batch expansion (MinkLoc3D:
        easy batches -> bigger ones) and the epoch's checkpoint."""
        start = time.perf_counter()
        lr = step.optimizer.param_groups[0]["lr"]  # the rate this epoch uses
        sums, nonzero, shares, count = self._epoch_batches(step, epoch)
        step.scheduler.step()
        check_weights(self.model, step.t, epoch, self.folder)
        share = float(np.mean(shares)) if shares else 0.0
        row = {
            "step": step.t + 1,
            "epoch": epoch + 1,
            "batch_size": step.sampler.batch_size,
            "updates": len(shares),  # optimizer steps (records: the step's data, updates)
            "lr": lr,
            "non_zero_share": share,
            "seconds": round(time.perf_counter() - start, 2),
        }
        means = {k: v / count for k, v in sums.items()}
        self.log.write(row, means, self.global_epoch, {k: v / count for k, v in nonzero.items()})
        self.global_epoch += 1
        cfg = self.cfg
        if curve.due(cfg.eval.curve_every, epoch, step.epochs):
            self._curve_point(step, epoch)
        if share < cfg.batch.expansion_threshold:
            size = int(step.sampler.batch_size * cfg.batch.expansion_rate)
            step.sampler.batch_size = min(size, cfg.batch.max)
        every = cfg.checkpoint.every_epochs
        if every and (epoch + 1) % every == 0 and epoch + 1 < step.epochs:
            self.folder.save_last(self._checkpoint(step.t, epoch + 1, step))

    def _epoch_batches(self, step: Step, epoch: int):
        """The epoch's optimizer steps: (sums of each term, batches it was non-zero on, each
        batch's non-zero share, batches)."""
        ctx = step.context(epoch)
        batches = step.sampler.epoch()
        sums, nonzero, shares = {}, {}, []
        bar = tqdm(
            batches,
            disable=None if self.progress else True,  # None: on a terminal only
            leave=False,
            unit="batch",
            desc=f"step {step.t + 1}/{len(self.protocol.steps)} {step.label} "
            f"epoch {epoch + 1}/{step.epochs} bs {step.sampler.batch_size}",
        )
        for ids in bar:
            terms, share = self._train_batch(step, ctx, ids)
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v
                nonzero[k] = nonzero.get(k, 0) + (v != 0.0)
            shares.append(share)
            bar.set_postfix(loss=f"{sum(terms.values()):.3f}", nz=f"{share:.2f}")
        return sums, nonzero, shares, max(len(batches), 1)

    def _train_batch(self, step: Step, ctx: StepContext, ids) -> tuple[dict[str, float], float]:
        """One optimizer step: the method's named terms plus the place loss, one backward."""
        batch = make_batch(
            step.data, step.clouds, ids, self.augment, self.generator, memory_start=step.n_new
        )
        batch = batch.to(self.device)
        chunked = None
        if 0 < self.cfg.batch.split < len(batch.clouds):  # bounded memory, see split.py
            out, chunked = split_pass.forward(self.model, batch.clouds, self.cfg.batch.split)
        else:
            out = ddp.sharded_forward(self.train_model, batch.clouds, self.world)
        if self.method.place_loss is not None:  # the method's own (contrastive) loss
            place, stats = self.method.place_loss(batch, out, ctx)
            out = dataclasses.replace(out, projection=stats.get("projection"))
        else:
            place, stats = self.loss_fn(out.embedding, batch.positives, batch.negatives)
        terms = {"place": place, **self.method.loss_terms(batch, out, ctx)}
        check_terms(terms, step.t, ctx.epoch, self.folder)
        total = sum(terms.values())
        step.optimizer.zero_grad(set_to_none=True)
        (total * self.world.size).backward()  # DDP averages; the global loss needs the sum
        if chunked is not None:
            split_pass.backward(chunked)  # the embeddings' gradient through the backbone
        ddp.unscale_global_gradients(self.method.trainable_modules(), self.world)
        step.optimizer.step()
        self.method.after_update(ctx)
        return {k: float(v.detach()) for k, v in terms.items()}, stats["non_zero_share"]

    # -- a step's set-up, and where a resumed step picks up ----------------------------------
    def _begin_step(self, t: int, mid_step: Checkpoint | None) -> Step:
        """The teacher, the step's mixed data and sampler, the method's ``before_step`` and the
        optimizer; with ``mid_step`` (a checkpoint inside this step) everything restored to it,
        here and nowhere else."""
        cfg, spec = self.cfg, self.protocol.steps[t]
        if t > 0:  # the frozen previous model (eval mode unless teacher.mode says train)
            self.teacher = copy.deepcopy(self.model)
            if mid_step is not None:  # self.model holds mid-step weights already
                self.teacher.load_state_dict(mid_step.teacher)
            freeze_as_teacher(self.teacher, cfg.teacher.mode)
        epochs, milestones = cfg.optim.schedule(t)
        # epochs after the step's own (a method consolidating what it learnt, e.g. kdf-compact);
        # the hooks' context keeps ``epochs`` = the step's own, so they can tell the two apart
        extra = self.method.consolidation_epochs(t) if t > 0 else 0
        replayed = self.memory if self.method.uses_memory() else ReplayMemory(0)
        data, clouds, _ = step_data(self.envs, spec.train, replayed)
        n_new = sum(len(self.envs[n].train) for n in spec.train)
        self._check_footprint(t, clouds)  # before hours of training, not when batch.max is hit
        sampler = PairBatchSampler(data, cfg.batch.initial, self.rng, n_new, self.memory_share)
        base = self._context(t, epochs, data, replayed)
        self.method.before_step(base)  # may create modules the optimizer must see
        params = list(self.model.parameters())
        params += [p for m in self.method.trainable_modules() for p in m.parameters()]
        optimizer = torch.optim.Adam(params, lr=cfg.optim.lr, weight_decay=cfg.optim.weight_decay)
        scheduler = torch.optim.lr_scheduler.MultiStepLR(optimizer, milestones, cfg.optim.gamma)
        step = Step(
            t, spec, data, clouds, n_new, sampler, optimizer, scheduler, epochs + extra, 0, base
        )
        if mid_step is not None:
            self._restore_mid_step(step, mid_step)
        return step

    def _context(self, t: int, epochs: int, data, replayed: ReplayMemory) -> StepContext:
        cfg, spec = self.cfg, self.protocol.steps[t]
        past = self.protocol.steps[t - 1].train if t > 0 else []
        return StepContext(
            t,
            tuple(spec.train),
            self.model,
            self.teacher,
            self.device,
            0,
            epochs,
            memory_batches=batch_source(
                self.envs, [], replayed, cfg.batch.initial, self.rng, self.device
            ),
            place_loss=self.loss_fn,
            data=data,
            steps=len(self.protocol.steps),
            past_batches=batch_source(
                self.envs, past, ReplayMemory(0), cfg.batch.initial, self.rng, self.device
            ),
            teacher_mode=cfg.teacher.mode,
            sample=torch.from_numpy(self.envs[spec.train[0]].clouds[:2]).to(self.device),
        )

    def _restore_mid_step(self, step: Step, state: Checkpoint) -> None:
        step.optimizer.load_state_dict(state.optimizer)
        step.scheduler.load_state_dict(state.scheduler)
        # never above the cap (a run may be resumed with a lowered batch.max)
        step.sampler.batch_size = min(state.batch_size, self.cfg.batch.max)
        self.method.load_state_dict(state.method)
        set_rng_state(state.rng, self.rng, self.generator)
        step.first_epoch = state.epoch

    def _take_initial(self, initial: Checkpoint) -> None:
        """Step 1 from another run: the same state after it as if trained here."""
        self.model.load_state_dict(initial.model)
        self.memory.load_state_dict(initial.memory)  # the random draw, and the rng after it
        if self.memory_updater.policy.needs_embeddings:  # this run's policy chooses again
            chosen = ReplayMemory(self.cfg.memory.pairs)
            for k, name in enumerate(self.protocol.steps[0].train):
                chosen = self.memory_updater.choose(
                    chosen, name, self.envs, self.model, self.device, (0, k)
                )
            self.memory.load_state_dict(chosen.state_dict())
        self.method.load_state_dict(initial.method)
        set_rng_state(initial.rng, self.rng, self.generator)
        # epochs count from the start of the protocol (TensorBoard, learning curves)
        self.global_epoch = initial.global_epoch
        self.recall[0] = np.array(initial.recall[0], dtype=float)
        self.recall_pct[0] = np.array(initial.recall_at_1pct[0], dtype=float)

    def _check_footprint(self, t: int, clouds: np.ndarray) -> None:
        """Warn if batch expansion up to ``batch.max`` cannot fit in memory, measured on the
        step's own clouds (sparse backbones keep more for denser scans). Every rank measures
        (synchronised batch norm needs them all); the main one warns."""
        probe = torch.from_numpy(clouds[: footprint.PROBE_CLOUDS]).to(self.device)
        per_cloud = footprint.saved_bytes_per_cloud(self.model, probe)
        if self.world.main:
            step = f"step {t + 1} ({'+'.join(self.protocol.steps[t].train)})"
            footprint.warn_if_cannot_fit(
                step,
                per_cloud,
                self.cfg.batch.max,
                self.cfg.batch.split,
                self.world.size,
                self.device,
            )

    def _finish_step(self, t: int) -> None:
        """Record the step's recall row and checkpoint everything the next step needs."""
        row = {
            n: self.recall[t, k] for k, n in enumerate(self.names) if np.isfinite(self.recall[t, k])
        }
        self.log.recall(t + 1, row)
        if self.world.main:  # where and how long (a step taken from initial_from: not here)
            # the code of this step (a run resumed on newer code is not its creation's code)
            code = {k: v for k, v in current_versions().items() if k.startswith("git_")}
            entry = {"eval_s": self.eval_seconds, **machine.describe(self.device),
                     "processes": self.world.size,
                     # `precision: auto` is bf16 on one machine, fp32 on another: named per step
                     "precision": precision_name(self.model),
                     **(self.step_sizes or {}), **code}  # fmt: skip
            self.folder.write_step_log(t + 1, entry)
        trained = [n for n in self.names if n in self.protocol.trained_environments()]
        self.folder.write_recall(
            self.recall[: t + 1], self.names, [f"step {i + 1}" for i in range(t + 1)],
            trained, self.recall_pct[: t + 1],
        )  # fmt: skip
        state = self._checkpoint(t + 1)
        self.folder.save_step(t + 1, dataclasses.replace(state, teacher=self._teacher_state()))
        if t + 1 < len(self.protocol.steps):
            self.folder.save_last(state)

    # -- checkpoints -------------------------------------------------------------------------
    def _teacher_state(self) -> dict | None:
        return self.teacher.state_dict() if self.teacher is not None else None

    def _checkpoint(self, next_step: int, epoch: int = 0, step: Step | None = None) -> Checkpoint:
        """``epoch`` == 0: the state at the start of step ``next_step``; otherwise after
        ``epoch`` epochs of it (then with ``step``'s optimizer, scheduler, batch size and the
        teacher)."""
        mid = epoch > 0 and step is not None
        return Checkpoint(
            next_step=next_step,
            epoch=epoch,
            backbone=self.cfg.backbone.model_dump(),
            place_kind=self.method.place_kind,
            model=self.model.state_dict(),
            method=self.method.state_dict(),
            memory=self.memory.state_dict(),
            rng=rng_state(self.rng, self.generator),
            recall=self.recall.tolist(),
            recall_at_1pct=self.recall_pct.tolist(),
            global_epoch=self.global_epoch,
            teacher=self._teacher_state() if mid else None,
            optimizer=step.optimizer.state_dict() if mid else None,
            scheduler=step.scheduler.state_dict() if mid else None,
            batch_size=step.sampler.batch_size if mid else None,
        )

    def _restore(self, state: Checkpoint) -> tuple[int, Checkpoint | None]:
        """The run-level state of a checkpoint; returns (step to continue, the checkpoint when
        it is inside that step, for ``_begin_step``)."""
        if state.backbone_name != self.cfg.backbone.name:
            raise ClprError(
                f"{self.folder}: checkpoint of backbone '{state.backbone_name}', "
                f"config says '{self.cfg.backbone.name}'"
            )
        self.model.load_state_dict(state.model)
        self.memory.load_state_dict(state.memory)
        self.recall = np.array(state.recall, dtype=float)
        self.recall_pct = np.array(state.recall_at_1pct, dtype=float)
        self.global_epoch = state.global_epoch
        if state.epoch == 0:  # at a step boundary
            self.method.load_state_dict(state.method)
            set_rng_state(state.rng, self.rng, self.generator)
            return state.next_step, None
        return state.next_step, state
