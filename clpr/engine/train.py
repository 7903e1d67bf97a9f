"""run_protocol: train step by step, replay memory mixed in, evaluate, record the recall matrix.

The loop is meant to be read top to bottom: the order of hooks, the single backward/step, batch
expansion, memory update, evaluation and checkpointing are all here.
"""

from __future__ import annotations

import copy
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from clpr.config import RunConfig, resolve_device
from clpr.data.artifacts import load_eval_set, load_training_set
from clpr.data.augment import AugmentConfig
from clpr.data.mixing import mix
from clpr.data.training import PairBatchSampler, load_training_clouds, make_batch
from clpr.engine import rundir
from clpr.eval.runner import describe_runs, score_environment
from clpr.losses.triplet import TripletLoss
from clpr.memory import ReplayMemory
from clpr.methods.base import StepContext, build_method
from clpr.models.build import build_backbone
from clpr.protocol import Protocol, check_prepared


@dataclass
class Environment:
    name: str
    train: object  # TrainingSet or None
    clouds: np.ndarray | None
    evals: list


def _load_environments(protocol: Protocol, prepared: Path, root: Path) -> dict[str, Environment]:
    index = json.loads((prepared / "prepared.json").read_text())["environments"]
    trained = set(protocol.trained_environments())
    out = {}
    for name, entry in protocol.environments.items():
        ts = clouds = None
        if name in trained:
            ts = load_training_set(prepared / index[name]["train"], root)
            clouds = load_training_clouds(ts, root)
        evals = [load_eval_set(prepared / index[s]["eval"], root) for s in entry.sets(name)]
        out[name] = Environment(name, ts, clouds, evals)
    return out


def evaluate(method, model, teacher, env: Environment, root: Path, device, batch: int) -> float:
    """Recall@1 (%) of one environment: the mean over its evaluation sets."""

    def describe(clouds: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(clouds).to(device)
        return method.describe(model, teacher, x).float().cpu().numpy()

    model.eval()
    with torch.no_grad():
        recalls = [
            score_environment(es, describe_runs(es, root, describe, batch)).recall_at_1
            for es in env.evals
        ]
    model.train()
    return float(np.mean(recalls))


def _stored(envs: dict[str, Environment], memory: ReplayMemory) -> list:
    """Each memory pair with its environment's training set and its two clouds, for ``mix``."""
    return [
        (p, envs[p.env].train, envs[p.env].clouds[p.anchor], envs[p.env].clouds[p.positive])
        for p in memory.pairs
    ]


def _step_data(envs: dict[str, Environment], names, memory: ReplayMemory):
    return mix([(envs[n].train, envs[n].clouds) for n in names], _stored(envs, memory))


def _memory_batches(envs, memory: ReplayMemory, batch_size: int, rng, device):
    """Batches of the replay memory alone (past environments), for methods such as EWC."""

    def batches():
        if not memory.pairs:
            return
        data, clouds, _ = mix([], _stored(envs, memory))
        for ids in PairBatchSampler(data, batch_size, rng).epoch():
            yield make_batch(data, clouds, ids).to(device)

    return batches


def run_protocol(
    cfg: RunConfig,
    protocol: Protocol,
    prepared: Path,
    run_dir: Path,
    force: bool = False,
    progress: bool = True,
) -> np.ndarray:
    prepared = Path(prepared)
    check_prepared(protocol, prepared)
    root = Path(json.loads((prepared / "prepared.json").read_text())["root"])
    rundir.create(run_dir, cfg.model_dump(), protocol.model_dump(), force)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    generator = torch.Generator().manual_seed(cfg.seed)
    device = resolve_device(cfg.device)
    envs = _load_environments(protocol, prepared, root)
    model = build_backbone(cfg.backbone.name, **cfg.backbone.params).to(device)
    method = build_method(cfg.method.name, cfg.method.params)
    memory = ReplayMemory(cfg.memory.pairs)
    loss_fn = TripletLoss(cfg.loss.margin, cfg.loss.swap, cfg.loss.mining)
    augment = AugmentConfig(**cfg.augment.model_dump())
    names = protocol.evaluated_environments()
    recall = np.full((len(protocol.steps), len(names)), np.nan)
    log = rundir.ScalarLog(run_dir)
    teacher = None
    for t, step in enumerate(protocol.steps):
        if t > 0:  # the frozen previous model, in eval mode (InCloud left BN in train mode)
            teacher = copy.deepcopy(model).eval().requires_grad_(False)
        data, clouds, _ = _step_data(envs, step.train, memory)
        sampler = PairBatchSampler(data, cfg.batch.initial, rng)
        optimizer = torch.optim.Adam(
            model.parameters(), lr=cfg.optim.lr, weight_decay=cfg.optim.weight_decay
        )
        scheduler = torch.optim.lr_scheduler.MultiStepLR(
            optimizer, cfg.optim.milestones, cfg.optim.gamma
        )
        extras = {
            "memory_batches": _memory_batches(envs, memory, cfg.batch.initial, rng, device),
            "place_loss": loss_fn,
        }
        ctx = StepContext(
            t, tuple(step.train), model, teacher, device, 0, cfg.optim.epochs, **extras
        )
        method.before_step(ctx)
        for epoch in range(cfg.optim.epochs):
            ctx = StepContext(
                t, tuple(step.train), model, teacher, device, epoch, cfg.optim.epochs, **extras
            )
            batches = sampler.epoch()
            sums, shares, start = {}, [], time.perf_counter()
            bar = tqdm(
                batches,
                disable=not progress,
                leave=False,
                unit="batch",
                desc=f"step {t + 1}/{len(protocol.steps)} {'+'.join(step.train)} "
                f"epoch {epoch + 1}/{cfg.optim.epochs} bs {sampler.batch_size}",
            )
            for ids in bar:
                batch = make_batch(data, clouds, ids, augment, generator).to(device)
                out = model(batch.clouds)
                place, stats = loss_fn(out.embedding, batch.positives, batch.negatives)
                terms = {"place": place, **method.loss_terms(batch, out, ctx)}
                total = sum(terms.values())
                optimizer.zero_grad(set_to_none=True)
                total.backward()
                optimizer.step()
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + float(v.detach())
                shares.append(stats["non_zero_share"])
                bar.set_postfix(
                    loss=f"{float(total.detach()):.3f}", nz=f"{stats['non_zero_share']:.2f}"
                )
            lr = optimizer.param_groups[0]["lr"]  # the rate this epoch used
            scheduler.step()
            share = float(np.mean(shares)) if shares else 0.0
            terms_mean = {k: v / max(len(batches), 1) for k, v in sums.items()}
            row = {
                "step": t + 1,
                "epoch": epoch + 1,
                "batch_size": sampler.batch_size,
                "lr": lr,
                "non_zero_share": share,
                "seconds": round(time.perf_counter() - start, 2),
            }
            log.write(row, terms_mean, t * cfg.optim.epochs + epoch)
            if share < cfg.batch.expansion_threshold:  # MinkLoc3D: easy batches -> bigger ones
                sampler.batch_size = min(
                    int(sampler.batch_size * cfg.batch.expansion_rate), cfg.batch.max
                )
        method.after_step(ctx)
        for name in step.train:
            memory.update(name, envs[name].train, rng)
        for name in step.evaluate:
            recall[t, names.index(name)] = evaluate(
                method, model, teacher, envs[name], root, device, cfg.eval.batch
            )
        log.recall(t + 1, {n: recall[t, names.index(n)] for n in step.evaluate})
        rundir.write_recall(
            run_dir, recall[: t + 1], names, [f"step {i + 1}" for i in range(t + 1)]
        )
        rundir.save_checkpoint(
            run_dir,
            t,
            {
                "step": t,
                "backbone": cfg.backbone.model_dump(),
                "model": model.state_dict(),
                "teacher": teacher.state_dict() if teacher is not None else None,
                "method": method.state_dict(),
                "memory": memory.state_dict(),
                "recall": recall[: t + 1].tolist(),
            },
        )
    log.close()
    return recall
