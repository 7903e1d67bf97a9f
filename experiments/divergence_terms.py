"""Backs docs/results.md, "When a claim of the paper fails" (Table IV): JS's training term is
0.41-0.55 of SKL's, not a quarter.

L_DKD's three divergences on one student and its teacher: is JS a quarter of SKL there?

Usage: python experiments/divergence_terms.py PREPARED STEP ENV RUN [RUN ...]
  e.g. (docs/results.md, Table IV on the plateaued schedule):
  data/synth-small-prepared 4 suburb \
    runs/sweeps/table4-plateau-synth-seed0/minkloc3d/kdf--{kl,js}/seed0

For each run, the model after STEP (the student) and after STEP - 1 (its teacher) describe
ENV's evaluation clouds on one CPU thread; each pair of descriptors gives KDF's per-dimension
distributions with the run's temperature and scale, and the three divergences are computed on
the same pairs (``clpr.losses.distillation.divergence_rows``, the loss's own code). For close
distributions KL and SKL agree to second order and JS is a quarter of them; a JS/SKL ratio that
training measured far from 1/4 then comes from the students, not the formula, when the same
pair gives about 1/4 here.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from clpr.data.artifacts import load_environment_eval_set
from clpr.eval.runner import describe_runs
from clpr.losses.distillation import DIVERGENCES, dimension_distributions, divergence_rows
from clpr.methods.kdf import KDF
from clpr.models.describe import on_device
from clpr.place.recognizer import PlaceRecognizer
from clpr.run import RunFolder


def embeddings(run: Path, step: int, eval_set, root) -> torch.Tensor:
    model = PlaceRecognizer.from_run(run, step=step, device="cpu").model
    runs = describe_runs(eval_set, root, on_device(lambda x: model(x).embedding, "cpu"))
    return torch.from_numpy(np.concatenate(runs))


def kdf_params(run: Path) -> KDF.Params:
    config = RunFolder(run).config_data()
    return KDF.Params(**(config["method"].get("params") or {}))


def main(argv: list[str]) -> None:
    if len(argv) < 4:
        raise SystemExit(__doc__.split("\n\n")[1])
    torch.set_num_threads(1)
    prepared, step, env, runs = Path(argv[0]), int(argv[1]), argv[2], [Path(a) for a in argv[3:]]
    eval_set, root = load_environment_eval_set(prepared, env)[:2]
    print("| run | trained with | " + " | ".join(DIVERGENCES) + " | JS / SKL | KL / SKL |")
    print("|---" * (len(DIVERGENCES) + 4) + "|")
    for run in runs:
        params = kdf_params(run)
        student = embeddings(run, step, eval_set, root)
        teacher = embeddings(run, step - 1, eval_set, root)
        log_p, log_q = dimension_distributions(
            student, teacher, params.temperature, params.temperature_scale
        )
        value = {d: float(divergence_rows(log_p, log_q, d).mean()) for d in DIVERGENCES}
        cells = [f"{value[d]:.5f}" for d in DIVERGENCES]
        cells += [f"{value['js'] / value['skl']:.3f}", f"{value['kl'] / value['skl']:.3f}"]
        print(f"| {run} | {params.divergence} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
