"""Mix the environments of a step and the replay memory into one training set (the data
pipeline's job, so methods never concatenate tensors).

Indices are global over the mix. Within an environment positives/non-negatives are kept; across
environments everything is a negative (different places). A memory cloud is positive only to its
stored partner, and not a negative to memory clouds of its own environment that were
non-negatives originally (so two stored places 5 m apart are not pushed apart).
"""

from __future__ import annotations

import numpy as np

from clpr.data.records import Neighbours, TrainingSet
from clpr.memory import MemoryPair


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
