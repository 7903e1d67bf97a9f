"""What a protocol will train, before anything trains (``clpr train --plan``): per step the
training scans, the replayed memory clouds and their shares, the final batch and its share,
the optimizer updates and the minutes it should take on this machine.

The shares are the continual-learning ratios a benchmark must get right to be in the paper's
regime (its replay memory is 512 clouds of 5.5k-22k training scans, its final batch 256): the
limits below are the paper's within 2x. Updates depend on batch expansion, which follows the
loss, so they are a range: the batch growing every epoch up to ``batch.max`` (fewest) or never
(most). The minutes come from a cost per cloud measured on this machine (``measure_costs``);
a method that distils from a teacher pays about one more inference pass per training cloud,
the upper figure. Pure but for ``measure_costs``, which runs the backbone.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import torch

# the paper's regime within 2x (Table I and its implementation details)
MEMORY_OF_STEP_MAX = 0.17  # memory / a later step's items (paper ~8 %)
MEMORY_OF_OLD_MAX = 0.10  # memory / any old environment's training scans (paper 2-9 %)
FINAL_BATCH_MAX = 0.10  # final batch / the step's environments' training scans (paper 1-5 %)
QUERIES_MIN = 300  # distinct queries per evaluated environment: one query <= 1/3 point


@dataclass(frozen=True)
class EnvironmentSizes:
    train_scans: int  # 0 for an evaluation-only environment
    eval_clouds: int  # clouds described to evaluate it
    queries: int  # distinct queries with a true match (clpr.eval.queries)


@dataclass(frozen=True)
class Costs:
    """Seconds per cloud on this machine: a training step (forward, loss, backward, Adam) and
    an inference pass (evaluation, and a teacher's forward)."""

    train_s: float
    eval_s: float


@dataclass(frozen=True)
class StepPlan:
    step: int
    train: tuple[str, ...]
    train_scans: int
    memory_clouds: int
    old_scans: int | None  # the smallest old environment's training scans (None at step 1)
    epochs: int
    final_batch: int
    updates_fewest: int  # the batch growing every epoch up to batch.max
    updates_most: int  # the batch never growing
    eval_clouds: int  # the step's end evaluation
    curve_points: int
    curve_clouds: int  # per curve point
    fewest_queries: int  # over the environments the step evaluates

    @property
    def memory_of_step(self) -> float:
        return self.memory_clouds / (self.train_scans + self.memory_clouds)

    @property
    def memory_of_old(self) -> float | None:
        return None if not self.old_scans else self.memory_clouds / self.old_scans

    @property
    def final_batch_of_step(self) -> float:
        return self.final_batch / self.train_scans

    def problems(self) -> list[str]:
        """What puts the step outside the paper's regime ([] when nothing does)."""
        out = []
        if self.step > 1 and self.memory_of_step > MEMORY_OF_STEP_MAX:
            out.append(f"memory {self.memory_of_step:.0%} of the step's items "
                       f"(> {MEMORY_OF_STEP_MAX:.0%})")  # fmt: skip
        if self.memory_of_old is not None and self.memory_of_old > MEMORY_OF_OLD_MAX:
            out.append(f"memory {self.memory_of_old:.0%} of an old environment "
                       f"(> {MEMORY_OF_OLD_MAX:.0%})")  # fmt: skip
        if self.final_batch_of_step > FINAL_BATCH_MAX:
            out.append(f"final batch {self.final_batch_of_step:.0%} of the step's scans "
                       f"(> {FINAL_BATCH_MAX:.0%})")  # fmt: skip
        if self.fewest_queries < QUERIES_MIN:
            out.append(f"{self.fewest_queries} queries in an evaluated environment "
                       f"(< {QUERIES_MIN})")  # fmt: skip
        return out

    def minutes(self, costs: Costs, teacher: bool) -> float:
        clouds = self.epochs * (self.train_scans + self.memory_clouds)
        per_cloud = costs.train_s + (costs.eval_s if teacher else 0.0)
        evaluated = self.eval_clouds + self.curve_points * self.curve_clouds
        return (clouds * per_cloud + evaluated * costs.eval_s) / 60


def plan_protocol(protocol, cfg, sizes: dict[str, EnvironmentSizes], replays: bool):
    """``cfg``: a ``RunConfig``; ``replays``: whether the method mixes the memory into its
    batches (a method that does not trains on no memory clouds)."""
    out, trained = [], []
    for t, step in enumerate(protocol.steps):
        epochs = cfg.optim.schedule(t)[0]
        scans = sum(sizes[e].train_scans for e in step.train)
        old = [sizes[e].train_scans for e in trained]
        memory = min(2 * cfg.memory.pairs, sum(old)) if (replays and t > 0) else 0
        items = scans + memory
        fewest, most = updates_range(items, epochs, cfg.batch)
        own = [e for e in step.evaluate if e in step.train]
        every = cfg.eval.curve_every
        curve_envs = own if cfg.eval.curve_environments == "current" else [
            e for e in step.evaluate if e in trained + list(step.train)]  # fmt: skip
        out.append(StepPlan(
            step=t + 1, train=tuple(step.train), train_scans=scans, memory_clouds=memory,
            old_scans=min(old) if old else None, epochs=epochs,
            final_batch=min(cfg.batch.max, items), updates_fewest=fewest, updates_most=most,
            eval_clouds=sum(sizes[e].eval_clouds for e in step.evaluate),
            curve_points=(epochs - 1) // every if every else 0,
            curve_clouds=sum(sizes[e].eval_clouds for e in curve_envs),
            fewest_queries=min(sizes[e].queries for e in step.evaluate),
        ))  # fmt: skip
        trained += [e for e in step.train if e not in trained]
    return out


def updates_range(items: int, epochs: int, batch) -> tuple[int, int]:
    """(fewest, most) optimizer updates of a step: batch expansion every epoch, or never."""
    size, fewest = batch.initial, 0
    for _ in range(epochs):
        fewest += math.ceil(items / size)
        size = min(int(size * batch.expansion_rate), batch.max)
    return fewest, epochs * math.ceil(items / batch.initial)


def plan_json(steps: list[StepPlan], costs: Costs | None) -> list[dict]:
    out = []
    for s in steps:
        row = {**asdict(s), "train": list(s.train), "memory_of_step": round(s.memory_of_step, 4),
               "memory_of_old": None if s.memory_of_old is None else round(s.memory_of_old, 4),
               "final_batch_of_step": round(s.final_batch_of_step, 4),
               "outside_regime": s.problems()}  # fmt: skip
        if costs is not None:
            row["minutes"] = round(s.minutes(costs, False), 2)
            row["minutes_with_teacher"] = round(s.minutes(costs, True), 2)
        out.append(row)
    return out


def measure_costs(
    model: torch.nn.Module, clouds: torch.Tensor, repeats: int = 2, loss=None
) -> Costs:
    """Seconds per cloud of a training step and of inference, after one warm-up each.
    ``loss(embedding)``: the step's loss (default a stand-in on the embedding: the triplet
    loss itself costs nothing measurable)."""
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-6)
    model.train()
    loss = loss or (lambda embedding: embedding.square().mean())

    def step():
        optimizer.zero_grad(set_to_none=True)
        loss(model(clouds).embedding).backward()
        optimizer.step()

    train_s = _timed(step, repeats) / len(clouds)
    model.eval()
    with torch.no_grad():
        eval_s = _timed(lambda: model(clouds), repeats) / len(clouds)
    return Costs(train_s, eval_s)


def _timed(fn, repeats: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats
