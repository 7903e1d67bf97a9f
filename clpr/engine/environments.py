"""A protocol's environments loaded from a prepared folder: the training sets with their clouds
in memory, and the evaluation sets; each environment resolves its scans under its own root
(datasets can be mixed)."""

from __future__ import annotations

from pathlib import Path

from clpr.data.artifacts import environment_root, load_eval_set, load_training_set, read_index
from clpr.protocol import Protocol
from clpr.training.batches import load_training_clouds
from clpr.training.mixing import Environment


def load_environments(protocol: Protocol, prepared: Path) -> dict[str, Environment]:
    index = read_index(prepared)
    entries = index["environments"]
    trained = set(protocol.trained_environments())
    out = {}
    for name, entry in protocol.environments.items():
        ts = clouds = None
        if name in trained:
            root = environment_root(index, name)
            ts = load_training_set(prepared / entries[name]["train"], root)
            clouds = load_training_clouds(ts, root)
        evals = []
        for s in entry.sets(name):
            root = environment_root(index, s)
            evals.append((load_eval_set(prepared / entries[s]["eval"], root), root))
        out[name] = Environment(name, ts, clouds, evals)
    return out
