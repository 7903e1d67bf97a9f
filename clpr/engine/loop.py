"""``ContinualRun``: train a protocol step by step, replay memory mixed in, evaluate each step.

Meant to be read top to bottom: the order of hooks, the single backward/step, batch expansion,
memory update, evaluation and checkpointing are all here. A checkpoint (``clpr.run.Checkpoint``)
is written after every ``checkpoint.every_epochs`` epochs and every step with everything needed
to continue exactly: a resumed run ends with the same recall matrix as an uninterrupted one.
Each step is entered one way: ``StepSource`` says whether it was trained already (another run,
the store of trained steps) and the loop takes it, or trains it. The run folder's life (created,
locked, finished) is ``clpr.engine.train``'s; a step's set-up is ``step_setup``'s, the state
as a checkpoint and back ``run_state``'s.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from clpr import machine
from clpr.config import RunConfig, resolve_device
from clpr.engine import curve, run_state
from clpr.engine import distributed as ddp
from clpr.engine import split as split_pass
from clpr.engine.descriptors import DescriptorCache
from clpr.engine.environments import load_environments
from clpr.engine.evaluation import Evaluation
from clpr.engine.guards import check_terms, check_weights
from clpr.engine.memory_update import MemoryUpdater
from clpr.engine.state import logged_rows, set_rng_state
from clpr.engine.step_setup import Step, begin_step
from clpr.engine.step_source import StepSource, TakenStep
from clpr.errors import ClprError
from clpr.losses.triplet import TripletLoss
from clpr.methods.base import StepContext, build_method
from clpr.models.build import build_backbone
from clpr.models.precision import precision_name, resolve_precision, set_precision
from clpr.protocol import Protocol
from clpr.run import Checkpoint, RunFolder
from clpr.run.folder import current_versions
from clpr.run.retrieval import record_from
from clpr.run.step_store import StepStore
from clpr.training.augment import AugmentConfig
from clpr.training.batches import make_batch
from clpr.training.memory import ReplayMemory
from clpr.training.memory_policies import build_policy


def _memory_policy(cfg: RunConfig):
    try:
        return build_policy(cfg.memory.policy, cfg.memory.policy_params)
    except ClprError as exc:
        raise ClprError(f"config key 'memory.policy': {exc}") from None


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
        store: StepStore | None = None,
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
        at_start = resume is None or (resume.next_step == 0 and resume.epoch == 0)
        self.source = StepSource(self, store, at_start)  # where a step trained already is
        self.log = self.curve = None
        self.step_sizes: dict | None = None  # the trained step's data sizes, for its step log
        self.taken_from: str | None = None  # where a step not trained here was trained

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

    # -- the protocol ------------------------------------------------------------------------
    def run(self, until_step: int | None = None) -> np.ndarray:
        """Train (or take) the protocol's steps; ``until_step``: stop after that step (1-based),
        its checkpoints written as for an interruption, so that the run resumes with the next."""
        resume = self.resume
        first_step, mid_step = run_state.restore(self, resume) if resume else (0, None)
        resumed_at = None if resume is None else (self.global_epoch, first_step)
        self.log = self.folder.scalar_log(logged_rows(resume), resumed_at)
        if self.cfg.eval.curve_every and self.world.main:
            self.curve = self.folder.curve_log(logged_rows(resume))
        if resume is None:  # so that a run killed in its first epoch can be resumed too
            self.folder.save_last(run_state.checkpoint_of(self, 0))
        try:
            last = len(self.protocol.steps)
            for t in range(first_step, last if until_step is None else min(until_step, last)):
                self.eval_seconds = self.step_sizes = self.taken_from = None
                inside = mid_step if t == first_step else None
                taken = self.source.find(t, at_step_start=inside is None)
                if taken is not None:
                    self._take_step(t, taken)
                else:
                    self._train_step(t, inside)
                self._finish_step(t, trained=taken is None)
        finally:
            self.log.close()
        return self.recall

    def _train_step(self, t: int, mid_step: Checkpoint | None) -> None:
        step = begin_step(self, t, mid_step)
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

    def _take_step(self, t: int, taken: TakenStep) -> None:
        """Step ``t`` trained elsewhere (``StepSource``): the state it ended with, evaluated with
        this run's method, or its recall row kept."""
        run_state.take(self, t, taken.state)
        self.taken_from = taken.origin
        if taken.choose_memory:  # this run's policy chooses from the taken weights
            chosen = ReplayMemory(self.cfg.memory.pairs)
            for k, name in enumerate(self.protocol.steps[0].train):
                chosen = self.memory_updater.choose(
                    chosen, name, self.envs, self.model, self.device, (0, k)
                )
            self.memory.load_state_dict(chosen.state_dict())
            set_rng_state(taken.state.rng, self.rng, self.generator)
        if taken.evaluate:
            epochs = self.cfg.optim.schedule(t)[0]
            self._evaluate_step(t, epochs + (self.method.consolidation_epochs(t) if t > 0 else 0))
        else:
            self.recall[t] = np.array(taken.state.recall[t], dtype=float)
            self.recall_pct[t] = np.array(taken.state.recall_at_1pct[t], dtype=float)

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
            self.folder.save_last(run_state.checkpoint_of(self, step.t, epoch + 1, step))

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

    def _finish_step(self, t: int, trained: bool) -> None:
        """Record the step's recall row and checkpoint everything the next step needs (a step
        trained here also in the store)."""
        row = {
            n: self.recall[t, k] for k, n in enumerate(self.names) if np.isfinite(self.recall[t, k])
        }
        self.log.recall(t + 1, row)
        if self.world.main:  # where and how long (a taken step: where it was trained)
            # the code of this step (a run resumed on newer code is not its creation's code)
            code = {k: v for k, v in current_versions().items() if k.startswith("git_")}
            here = machine.describe(self.device, precision=precision_name(self.model))
            entry = {"eval_s": self.eval_seconds, **here, "processes": self.world.size,
                     **(self.step_sizes or {}), **code}  # fmt: skip
            if self.taken_from:
                entry["taken_from"] = self.taken_from
            if self.source.step_key():  # what the next step's key chains on
                entry["step_key"] = self.source.step_key()
            self.folder.write_step_log(t + 1, entry)
        trained = [n for n in self.names if n in self.protocol.trained_environments()]
        self.folder.write_recall(
            self.recall[: t + 1], self.names, [f"step {i + 1}" for i in range(t + 1)],
            trained, self.recall_pct[: t + 1],
        )  # fmt: skip
        state = run_state.checkpoint_of(self, t + 1)
        closed = dataclasses.replace(state, teacher=run_state.teacher_state(self))
        if trained and self.world.main:  # in the store before the folder shows the step done
            self.source.keep(t, closed, self.folder.path)
        self.folder.save_step(t + 1, closed)
        if t + 1 < len(self.protocol.steps):
            self.folder.save_last(state)
