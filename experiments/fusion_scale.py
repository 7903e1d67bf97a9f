"""Backs docs/results.md, "When a claim of the paper fails" (KDF-C against CCL): what fusion does
on the last step's environment.

Does one half of a fused descriptor outweigh the other? Each half's scale and Recall@1 by step.

Usage: python experiments/fusion_scale.py PREPARED RUN
  e.g. (docs/results.md, the KDF-C claims):
  data/synth-small-prepared runs/sweeps/table2-plateau-synth/minkloc3d/kdf-c/seed0

Fusion retrieves with teacher(x) (+) student(x), each half as the network gives it, so the fused
squared distance is the sum of the halves' and the half with the larger scale decides. For every
step after the first and every environment the run's recall matrix has there, both halves are
embedded from the step's checkpoint (one CPU thread) exactly as evaluation does; printed: each
half's median descriptor norm, the Recall@1 of the teacher alone, the student alone, the fused
descriptor as recorded (``fused``, to be checked against the run's recall matrix) and the fused
descriptor with each half scaled to unit length first (``fused, unit halves``); then mR@1 and
F of each descriptor's recall matrix (step 1's row is the step-1 model's for every column).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from clpr.data.artifacts import load_environment_eval_set
from clpr.eval.continual import forgetting, mean_final_recall
from clpr.eval.runner import describe_runs, score_environment
from clpr.models.describe import on_device
from clpr.place.recognizer import PlaceRecognizer

VARIANTS = ("teacher", "student", "fused", "fused, unit halves")


def unit(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)


def variants(teacher: list, student: list) -> dict[str, list]:
    """Per-run descriptors of each variant, from the two halves' per-run descriptors."""
    return {
        "teacher": teacher,
        "student": student,
        "fused": [np.concatenate([t, s], 1) for t, s in zip(teacher, student)],
        "fused, unit halves": [
            np.concatenate([unit(t), unit(s)], 1) for t, s in zip(teacher, student)
        ],  # fmt: skip
    }


def step_row(run: Path, step: int, sets: dict) -> dict:
    """{env: {norms, Recall@1 per variant}} after ``step``; ``sets``: {env: (eval set, root)}."""
    recognizer = PlaceRecognizer.from_run(run, step=step, device="cpu")
    if recognizer.teacher is None:
        raise SystemExit(f"{run}: step {step} has no teacher (not a fused run?)")
    out = {}
    for env, (eval_set, root) in sets.items():
        halves = [describe_runs(eval_set, root, on_device(lambda x, n=net: n(x).embedding, "cpu"))
                  for net in (recognizer.teacher, recognizer.model)]  # fmt: skip
        norms = [float(np.median(np.linalg.norm(np.concatenate(h), axis=1))) for h in halves]
        recall = {name: score_environment(eval_set, emb).recall_at_1
                  for name, emb in variants(*halves).items()}  # fmt: skip
        out[env] = {"norms": norms, "recall": recall}
    return out


def main(argv: list[str]) -> None:
    if len(argv) != 2:
        raise SystemExit(__doc__.split("\n\n")[1])
    torch.set_num_threads(1)
    prepared, run = Path(argv[0]), Path(argv[1])
    recorded = json.loads((run / "recall_matrix.json").read_text())
    envs, trained = recorded["environments"], recorded["trained"]
    matrix = np.array(recorded["recall_at_1"], dtype=float)  # None -> nan
    columns = [envs.index(e) for e in trained]
    ours = {v: matrix.copy() for v in VARIANTS}  # row 1 is the step-1 model's for every variant
    print("| step | environment | teacher norm | student norm | recorded | "
          + " | ".join(VARIANTS) + " |\n|" + "---|" * (5 + len(VARIANTS)))  # fmt: skip
    present = [e for k, e in enumerate(envs) if np.isfinite(matrix[1:, k]).any()]
    loaded = {env: load_environment_eval_set(prepared, env)[:2] for env in present}  # read once
    for step in range(2, len(matrix) + 1):
        sets = {e: loaded[e] for e, v in zip(envs, matrix[step - 1]) if np.isfinite(v)}
        for env, row in step_row(run, step, sets).items():
            k = envs.index(env)
            for v in VARIANTS:
                ours[v][step - 1, k] = row["recall"][v]
            cells = " | ".join(f"{row['recall'][v]:.1f}" for v in VARIANTS)
            print(
                f"| {step} | {env} | {row['norms'][0]:.3g} | {row['norms'][1]:.3g} | "
                f"{matrix[step - 1, k]:.1f} | {cells} |"
            )
    print("\n| descriptor | mR@1 | F |\n|---|---|---|")
    for v in VARIANTS:
        sub = ours[v][:, columns]
        print(f"| {v} | {mean_final_recall(sub):.2f} | {forgetting(sub):.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
