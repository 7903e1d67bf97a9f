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
import yaml
from tqdm import tqdm

from clpr.config import OptimConfig, RunConfig, resolve_device
from clpr.data.artifacts import load_eval_set, load_training_set
from clpr.data.augment import AugmentConfig
from clpr.data.mixing import mix
from clpr.data.training import PairBatchSampler, load_training_clouds, make_batch
from clpr.engine import rundir
from clpr.errors import ClprError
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


def evaluate(
    method, model, teacher, env: Environment, root: Path, device, batch: int
) -> tuple[float, float]:
    """(Recall@1, Recall@1%) (%) of one environment: means over its evaluation sets (Recall@1%
    is NaN for single-session evaluation)."""

    def describe(clouds: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(clouds).to(device)
        return method.describe(model, teacher, x).float().cpu().numpy()

    model.eval()
    with torch.no_grad():
        results = [
            score_environment(es, describe_runs(es, root, describe, batch)) for es in env.evals
        ]
    model.train()
    return (
        float(np.mean([r.recall_at_1 for r in results])),
        float(np.mean([r.recall_at_1pct for r in results])),
    )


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


def _rng_state(rng: np.random.Generator, generator: torch.Generator) -> dict:
    return {
        "numpy": rng.bit_generator.state,
        "augment": generator.get_state(),
        "torch": torch.get_rng_state(),
    }


def _set_rng_state(state: dict, rng: np.random.Generator, generator: torch.Generator) -> None:
    rng.bit_generator.state = state["numpy"]
    generator.set_state(state["augment"])
    torch.set_rng_state(state["torch"])


def _load_initial(cfg: RunConfig, method) -> dict:
    """The step-1 checkpoint of ``cfg.initial_from``, checked to match this run's step 1."""
    source = Path(cfg.initial_from)
    path = source / "checkpoints" / "step_1.pt"
    if not path.is_file():
        raise ClprError(f"initial_from: {path} not found (is it a finished step 1 of a run?)")
    other = yaml.safe_load((source / "config.yaml").read_text())
    mine = cfg.model_dump()
    for key in ("seed", "protocol", "backbone", "memory", "batch", "loss", "augment"):
        if other.get(key) != mine[key]:
            raise ClprError(
                f"initial_from: {source} has a different '{key}' ({other.get(key)!r}); "
                f"its step 1 is not this run's step 1"
            )
    theirs = OptimConfig.model_validate(other["optim"])
    for key in ("lr", "weight_decay", "gamma"):
        if getattr(theirs, key) != getattr(cfg.optim, key):
            raise ClprError(f"initial_from: {source} has a different 'optim.{key}'")
    if theirs.schedule(0) != cfg.optim.schedule(0):
        raise ClprError(f"initial_from: {source} trained step 1 for other epochs/milestones")
    state = torch.load(path, map_location="cpu", weights_only=False)
    if state.get("place_kind", "triplet") != method.place_kind:
        raise ClprError(
            f"initial_from: {source} trained step 1 with the {state.get('place_kind')} loss, "
            f"method '{cfg.method.name}' uses the {method.place_kind} loss"
        )
    return state


def _train_epoch(
    cfg,
    t,
    step,
    n_steps,
    epoch,
    sampler,
    data,
    clouds,
    n_new,
    model,
    method,
    loss_fn,
    augment,
    generator,
    optimizer,
    ctx,
    progress,
):
    """One pass over the step's data; returns (mean loss terms, mean non-zero triplet share)."""
    batches = sampler.epoch()
    sums, shares = {}, []
    bar = tqdm(
        batches,
        disable=not progress,
        leave=False,
        unit="batch",
        desc=f"step {t + 1}/{n_steps} {'+'.join(step.train)} "
        f"epoch {epoch + 1}/{ctx.epochs} bs {sampler.batch_size}",
    )
    for ids in bar:
        batch = make_batch(data, clouds, ids, augment, generator, memory_start=n_new)
        batch = batch.to(ctx.device)
        out = model(batch.clouds)
        place, stats = method.place_loss(batch, out, ctx)
        terms = {"place": place, **method.loss_terms(batch, out, ctx)}
        total = sum(terms.values())
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        optimizer.step()
        method.after_update(ctx)
        for k, v in terms.items():
            sums[k] = sums.get(k, 0.0) + float(v.detach())
        shares.append(stats["non_zero_share"])
        bar.set_postfix(loss=f"{float(total.detach()):.3f}", nz=f"{stats['non_zero_share']:.2f}")
    means = {k: v / max(len(batches), 1) for k, v in sums.items()}
    return means, float(np.mean(shares)) if shares else 0.0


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
    method = build_method(cfg.method.name, cfg.method.params)
    initial = _load_initial(cfg, method) if cfg.initial_from else None
    root = Path(json.loads((prepared / "prepared.json").read_text())["root"])
    rundir.create(run_dir, cfg.model_dump(), protocol.model_dump(), force)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    generator = torch.Generator().manual_seed(cfg.seed)
    device = resolve_device(cfg.device)
    envs = _load_environments(protocol, prepared, root)
    model = build_backbone(cfg.backbone.name, **cfg.backbone.params).to(device)
    # The memory is kept for every method (so runs can share step 1), mixed in only for those
    # that use it.
    memory = ReplayMemory(cfg.memory.pairs)
    no_memory = ReplayMemory(0)
    loss_fn = TripletLoss(cfg.loss.margin, cfg.loss.swap, cfg.loss.mining)
    augment = AugmentConfig(**cfg.augment.model_dump())
    names = protocol.evaluated_environments()
    recall = np.full((len(protocol.steps), len(names)), np.nan)
    recall_pct = recall.copy()
    log = rundir.ScalarLog(run_dir)
    teacher, global_epoch = None, 0
    for t, step in enumerate(protocol.steps):
        if t > 0:  # the frozen previous model, in eval mode (InCloud left BN in train mode)
            teacher = copy.deepcopy(model).eval().requires_grad_(False)
        if t == 0 and initial is not None:  # step 1 comes from another run: same state after it
            model.load_state_dict(initial["model"])
            memory.load_state_dict(initial["memory"])
            method.load_state_dict(initial["method"])
            _set_rng_state(initial["rng"], rng, generator)
            recall[0] = np.array(initial["recall"][0], dtype=float)
            recall_pct[0] = np.array(initial.get("recall_at_1pct", [[np.nan] * len(names)])[0])
            _finish_step(
                run_dir,
                t,
                cfg,
                protocol,
                recall,
                recall_pct,
                model,
                None,
                method,
                memory,
                rng,
                generator,
                log,
            )
            continue
        epochs, milestones = cfg.optim.schedule(t)
        replayed = memory if method.uses_memory() else no_memory
        data, clouds, _ = _step_data(envs, step.train, replayed)
        n_new = sum(len(envs[n].train) for n in step.train)
        sampler = PairBatchSampler(data, cfg.batch.initial, rng)
        extras = {
            "memory_batches": _memory_batches(envs, replayed, cfg.batch.initial, rng, device),
            "place_loss": loss_fn,
            "data": data,
            "steps": len(protocol.steps),
        }
        ctx = StepContext(t, tuple(step.train), model, teacher, device, 0, epochs, **extras)
        method.before_step(ctx)  # may create modules the optimizer must see (projectors)
        params = list(model.parameters())
        params += [p for m in method.trainable_modules() for p in m.parameters()]
        optimizer = torch.optim.Adam(params, lr=cfg.optim.lr, weight_decay=cfg.optim.weight_decay)
        scheduler = torch.optim.lr_scheduler.MultiStepLR(optimizer, milestones, cfg.optim.gamma)
        for epoch in range(epochs):
            ctx = StepContext(t, tuple(step.train), model, teacher, device, epoch, epochs, **extras)
            start = time.perf_counter()
            lr = optimizer.param_groups[0]["lr"]  # the rate this epoch uses
            terms, share = _train_epoch(
                cfg,
                t,
                step,
                len(protocol.steps),
                epoch,
                sampler,
                data,
                clouds,
                n_new,
                model,
                method,
                loss_fn,
                augment,
                generator,
                optimizer,
                ctx,
                progress,
            )
            scheduler.step()
            row = {
                "step": t + 1,
                "epoch": epoch + 1,
                "batch_size": sampler.batch_size,
                "lr": lr,
                "non_zero_share": share,
                "seconds": round(time.perf_counter() - start, 2),
            }
            log.write(row, terms, global_epoch)
            global_epoch += 1
            if share < cfg.batch.expansion_threshold:  # MinkLoc3D: easy batches -> bigger ones
                sampler.batch_size = min(
                    int(sampler.batch_size * cfg.batch.expansion_rate), cfg.batch.max
                )
        method.after_step(ctx)
        for name in step.train:
            memory.update(name, envs[name].train, rng)
        for name in step.evaluate:
            k = names.index(name)
            recall[t, k], recall_pct[t, k] = evaluate(
                method, model, teacher, envs[name], root, device, cfg.eval.batch
            )
        _finish_step(
            run_dir,
            t,
            cfg,
            protocol,
            recall,
            recall_pct,
            model,
            teacher,
            method,
            memory,
            rng,
            generator,
            log,
        )
    log.close()
    return recall


def _finish_step(
    run_dir,
    t,
    cfg,
    protocol,
    recall,
    recall_pct,
    model,
    teacher,
    method,
    memory,
    rng,
    generator,
    log,
):
    """Record the step's recall row and checkpoint everything the next step needs."""
    names = protocol.evaluated_environments()
    log.recall(t + 1, {n: recall[t, k] for k, n in enumerate(names) if np.isfinite(recall[t, k])})
    rundir.write_recall(
        run_dir,
        recall[: t + 1],
        names,
        [f"step {i + 1}" for i in range(t + 1)],
        trained=[n for n in names if n in protocol.trained_environments()],
        recall_at_1pct=recall_pct[: t + 1],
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
            "place_kind": method.place_kind,
            "memory": memory.state_dict(),
            "rng": _rng_state(rng, generator),
            "recall": recall[: t + 1].tolist(),
            "recall_at_1pct": recall_pct[: t + 1].tolist(),
        },
    )
