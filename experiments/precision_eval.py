"""Backs docs/results.md, "bf16 against fp32": bf16 evaluation loses no recall beyond the seeds'
spread.

Does bf16 lose recall at evaluation or in training? One checkpoint embedded in fp32 and in bf16.

Usage: python experiments/precision_eval.py PREPARED RUN STEP ENV [ENV ...]
  e.g. (docs/results.md, "Every backbone through the protocol"):
  data/synth-small-prepared runs/sweeps/table2-seeds-transloc3d/transloc3d/fine-tuning/seed0 1 urban

The model after STEP (not fused: the model's own descriptor) describes each environment's
evaluation set twice on one CPU thread, with the backbone's forward in fp32 and under bf16
autocast (what ``precision: bf16``, or ``auto`` on a CPU with native bf16, evaluates with).
Printed per environment: Recall@1 of each, the median relative difference between the two
descriptors of a scan (||bf16 - fp32|| / ||fp32||), and the median relative gap between a
query's first and second database distances in fp32 ((d2 - d1) / d1): a bf16 error as large as
that gap reorders neighbours. A run trained in bf16 that recalls as much in fp32 as in bf16 lost
its recall in training, not in the descriptor's rounding.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from clpr.data.artifacts import load_environment_eval_set
from clpr.eval.runner import describe_runs, score_environment
from clpr.models.describe import on_device
from clpr.models.precision import set_precision
from clpr.place.recognizer import PlaceRecognizer


def descriptors(model, eval_set, root, dtype) -> list[np.ndarray]:
    set_precision(model, dtype)
    return describe_runs(eval_set, root, on_device(lambda x: model(x).embedding, "cpu"))


def first_gap(runs: list[np.ndarray]) -> float:
    """Median (d2 - d1) / d1 over the other runs' scans against the set's first run."""
    if len(runs) < 2:
        return float("nan")
    database, queries = runs[0], np.concatenate(runs[1:])
    d = np.sqrt(((queries[:, None, :] - database[None, :, :]) ** 2).sum(-1))
    d.sort(axis=1)
    return float(np.median((d[:, 1] - d[:, 0]) / np.maximum(d[:, 0], 1e-12)))


def main(argv: list[str]) -> None:
    if len(argv) < 4:
        raise SystemExit(__doc__.split("\n\n")[1])
    torch.set_num_threads(1)
    prepared, run, step, envs = Path(argv[0]), Path(argv[1]), int(argv[2]), argv[3:]
    model = PlaceRecognizer.from_run(run, step=step, device="cpu").model
    print("| environment | R@1 fp32 | R@1 bf16 | median relative difference | "
          "median first gap (fp32) |\n|---|---|---|---|---|")  # fmt: skip
    for env in envs:
        eval_set, root = load_environment_eval_set(prepared, env)[:2]
        full = descriptors(model, eval_set, root, None)
        half = descriptors(model, eval_set, root, torch.bfloat16)
        a, b = np.concatenate(full), np.concatenate(half)
        rel = np.linalg.norm(b - a, axis=1) / np.maximum(np.linalg.norm(a, axis=1), 1e-12)
        r_full = score_environment(eval_set, full).recall_at_1
        r_half = score_environment(eval_set, half).recall_at_1
        print(f"| {env} | {r_full:.1f} | {r_half:.1f} | {np.median(rel):.4f} | "
              f"{first_gap(full):.4f} |")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
