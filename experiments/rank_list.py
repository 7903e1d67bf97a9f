"""Backs docs/results.md, "When a claim of the paper fails" (Table V, RKD): the list KDF's soft
rank sees holds several positives per query on `small`.

What KDF's soft rank sees per query: the list it ranks (the batch) and the positives in it.

Usage: python experiments/rank_list.py [--prepared data/synth-small-prepared]
    [--runs runs/sweeps/table2-plateau-synth/minkloc3d/kdf/seed0 ...]

L_RKD ranks every element of the batch for every query, so its list is the batch: 16 clouds
at first and up to ``batch.max`` once batch expansion grows it. For each training environment
of ``synth-4step``, the engine's pair sampler (``PairBatchSampler``) draws one epoch at several
batch sizes, and the mean number of positives per element in its batch is counted (the paper's
pair sampler guarantees one; more come by chance from nearby scans). ``--runs``: the batch sizes
those runs actually trained with, per step (their ``scalars.csv``), i.e. the list lengths the
soft rank saw.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from clpr.data.artifacts import environment_root, load_training_set, read_index
from clpr.protocol import load_protocol
from clpr.run import RunFolder
from clpr.training.batches import PairBatchSampler, masks

SIZES = (16, 64, 256)


def positives_per_element(ts, batch_size: int, seed: int = 0) -> tuple[float, float]:
    """Mean positives per element in its batch, and their share of the list, over one epoch."""
    sampler = PairBatchSampler(ts, batch_size, np.random.default_rng(seed))
    counts, shares = [], []
    for ids in sampler.epoch():
        positives, _ = masks(ts, ids)
        per = positives.sum(1).numpy()
        counts += per.tolist()
        shares += (per / max(len(ids) - 1, 1)).tolist()
    return float(np.mean(counts)), float(np.mean(shares))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prepared", type=Path, default=Path("data/synth-small-prepared"))
    parser.add_argument("--runs", type=Path, nargs="*", default=[])
    args = parser.parse_args()
    protocol = load_protocol("synth-4step")
    index = read_index(args.prepared)
    print("| environment | training scans | " + " | ".join(f"batch {b}" for b in SIZES) + " |")
    print("|---|---|" + "---|" * len(SIZES))
    for name in protocol.trained_environments():
        entry = index["environments"][name]
        ts = load_training_set(args.prepared / entry["train"], environment_root(index, name))
        cells = []
        for size in SIZES:
            count, share = positives_per_element(ts, size)
            cells.append(f"{count:.2f} ({100 * share:.1f} %)")
        print(f"| {name} | {len(ts)} | " + " | ".join(cells) + " |")
    print("\npositives per element in its batch, mean over one epoch (share of the ranked list)")
    for folder in args.runs:
        sizes = RunFolder(folder).batch_sizes_per_step()  # [first, largest] per step
        text = ", ".join(f"step {s}: {a} -> {b}" for s, (a, b) in sizes.items())
        print(f"\n{folder}: batch size (first -> largest) {text}")


if __name__ == "__main__":
    main()
