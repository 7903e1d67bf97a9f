"""Mix the environments of a step and the replay memory into one training set (the data
pipeline's job, so methods never concatenate tensors).

Indices are global over the mix. Within an environment positives/non-negatives are kept; across
environments everything is a negative (different places). A memory cloud is positive only to its
stored partner, and not a negative to memory clouds of its own environment that were
non-negatives originally (so two stored places 5 m apart are not pushed apart).

The replay helpers below (``step_data``, ``batch_source``) give the engine a step's mixed data
and the batch sources that methods read through their step context.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clpr.data.records import Neighbours, TrainingSet
from clpr.training.batches import PairBatchSampler, make_batch
from clpr.training.memory import MemoryPair, ReplayMemory


def mix(
    parts: list[tuple[TrainingSet, np.ndarray]],
    memory: list[tuple[MemoryPair, TrainingSet, np.ndarray, np.ndarray]],
):
    """``parts``: (set, clouds) per trained environment; ``memory``: (pair, its environment's
    set, anchor cloud, positive cloud). Returns (mixed TrainingSet, clouds, env label per item)."""
    rel, stamps, pos, runs, positives, nonneg, clouds, envs = [], [], [], [], [], [], [], []
    offset = 0
    for ts, cl in parts:
        n = len(ts)
        rel += ts.rel_paths
        stamps.append(ts.timestamps)
        pos.append(ts.positions)
        runs.append(ts.runs)
        positives += [ts.positives[i] + offset for i in range(n)]
        nonneg += [ts.non_negatives[i] + offset for i in range(n)]
        clouds.append(cl)
        envs += [ts.env] * n
        offset += n
    mem_index = {}  # (env, original index) -> global index
    for k, (pair, _, _, _) in enumerate(memory):
        mem_index[(pair.env, pair.anchor)] = offset + 2 * k
        mem_index[(pair.env, pair.positive)] = offset + 2 * k + 1
    for k, (pair, ts, a_cloud, p_cloud) in enumerate(memory):
        a, p = offset + 2 * k, offset + 2 * k + 1
        for me, partner, original in ((a, p, pair.anchor), (p, a, pair.positive)):
            rel.append(ts.rel_paths[original])
            stamps.append(ts.timestamps[original : original + 1])
            pos.append(ts.positions[original : original + 1])
            runs.append(ts.runs[original : original + 1])
            positives.append(np.array([partner]))
            near = [
                mem_index[(pair.env, j)]
                for j in ts.non_negatives[original]
                if (pair.env, j) in mem_index
            ]
            nonneg.append(np.unique(np.array([me, partner] + near)))
            envs.append(pair.env)
        clouds.append(np.stack([a_cloud, p_cloud]))
    first = parts[0][0] if parts else memory[0][1]  # memory alone: EWC's past-data batches
    mixed = TrainingSet(
        env="+".join(ts.env for ts, _ in parts) or "memory",
        thresholds=first.thresholds,
        rel_paths=rel,
        timestamps=np.concatenate(stamps),
        positions=np.concatenate(pos),
        positives=Neighbours.from_lists(positives),
        non_negatives=Neighbours.from_lists(nonneg),
        runs=np.concatenate(runs),
        run_names=first.run_names,
    )
    return mixed, np.concatenate(clouds).astype(np.float32), np.array(envs)


@dataclass
class Environment:
    """One environment of a protocol, loaded: its training set (with its clouds in memory; None
    for evaluation-only environments) and its evaluation sets with the roots their scans
    resolve under."""

    name: str
    train: TrainingSet | None
    clouds: np.ndarray | None
    evals: list


def stored_pairs(envs: dict[str, Environment], memory: ReplayMemory) -> list:
    """Each memory pair with its environment's training set and its two clouds, for ``mix``."""
    return [
        (p, envs[p.env].train, envs[p.env].clouds[p.anchor], envs[p.env].clouds[p.positive])
        for p in memory.pairs
    ]


def step_data(envs: dict[str, Environment], names, memory: ReplayMemory):
    """The step's environments mixed with the replay memory: (TrainingSet, clouds, env labels);
    memory items come last."""
    return mix([(envs[n].train, envs[n].clouds) for n in names], stored_pairs(envs, memory))


def batch_source(envs, names, memory: ReplayMemory, batch_size: int, rng, device):
    """A callable giving one pass of un-augmented batches over ``step_data(envs, names,
    memory)``: the replay memory alone (``names`` empty) or environments' own data (an empty
    memory, e.g. the previous step's data for EWC's Fisher). Nothing to give: no batches."""

    def batches():
        if not names and not memory.pairs:
            return
        data, clouds, _ = step_data(envs, names, memory)
        for ids in PairBatchSampler(data, batch_size, rng).epoch():
            yield make_batch(data, clouds, ids).to(device)

    return batches
