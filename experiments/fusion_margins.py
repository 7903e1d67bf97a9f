"""Backs docs/results.md, "When a claim of the paper fails" (Table V, fusion): the fused descriptor
follows the half with the larger margin, not the larger scale.

Why KDF's fused descriptor picks the right half's top-1, or not, where only one half is right.

Usage: python experiments/fusion_margins.py PREPARED ENV TWIN_RUN [TWIN_RUN ...]
  e.g. (docs/results.md, L_RKD beside L_DKD and fusion),
  R=runs/sweeps/kdf-memory-share-plateau-synth/minkloc3d:
  data/synth-small-prepared urban $R/base---rkd---dkd--share-0.1/seed1
  $R/base---dkd--share-0.1/seed1

An unfused twin's last checkpoint holds the student (the step's model) and the teacher (the
previous step's); retrieval with the fused descriptor teacher(x) (+) student(x) ranks database
scans by the sum of the halves' squared distances. Both halves are embedded here (one CPU
thread) on ENV's evaluation set, exactly as evaluation does, and for every query with a true
match the three top-1s are compared. Where exactly one half is right, the fused top-1 is the
right half's when that half's margin (how much farther, in squared distance in its own space,
the query is from the other half's top-1 than from its own) exceeds the wrong half's, unless
a third scan near the top of both halves beats both; printed: those shares, the median
margins (relative to each half's median squared distance to its top-1, so the halves' scales
compare), and the third scans' median rank in each half. Teacher, student and fused Recall@1
are printed beside, to be checked against the run's recorded recall matrix (the fused row's
for the fused column).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from clpr.data.artifacts import load_environment_eval_set
from clpr.eval.runner import describe_runs
from clpr.models.describe import on_device
from clpr.place.recognizer import PlaceRecognizer


def squared(database: np.ndarray, queries: np.ndarray) -> np.ndarray:
    d, q = database.astype(np.float64), queries.astype(np.float64)
    return np.maximum((q**2).sum(1)[:, None] + (d**2).sum(1)[None, :] - 2 * q @ d.T, 0.0)


def embed(twin: Path, prepared: Path, env: str):
    recognizer = PlaceRecognizer.from_run(twin, device="cpu")
    if recognizer.teacher is None:
        raise SystemExit(f"{twin}: its last checkpoint has no teacher (a step-1 run?)")
    eval_set, root, _ = load_environment_eval_set(prepared, env)
    if eval_set.style != "multi_session":
        raise SystemExit(f"{env}: a single-session set; this measures multi-session sets")
    halves = {}
    for name, net in (("teacher", recognizer.teacher), ("student", recognizer.model)):
        halves[name] = describe_runs(eval_set, root, on_device(lambda x, n=net: n(x).embedding,
                                                               "cpu"))  # fmt: skip
    return eval_set, halves


def query_rows(eval_set, halves) -> dict[str, np.ndarray]:
    """Per query with a true match: the halves' squared distances to the three top-1s."""
    rows: dict[str, list] = {k: [] for k in ("t_ok", "s_ok", "f_ok", "f_is_t", "f_is_s",
                                             "t_margin", "s_margin", "t_top", "s_top",
                                             "f_rank_t", "f_rank_s")}  # fmt: skip
    for (q, d), truth in sorted(eval_set.matches.items()):
        if q == d:
            continue
        dt = squared(halves["teacher"][d], halves["teacher"][q])
        ds = squared(halves["student"][d], halves["student"][q])
        for i in np.flatnonzero(truth.counts() > 0):
            t, s, f = int(dt[i].argmin()), int(ds[i].argmin()), int((dt[i] + ds[i]).argmin())
            true = set(truth[i].tolist())
            rows["t_ok"].append(t in true), rows["s_ok"].append(s in true)
            rows["f_ok"].append(f in true)
            rows["f_is_t"].append(f == t), rows["f_is_s"].append(f == s)
            rows["t_margin"].append(dt[i, s] - dt[i, t])
            rows["s_margin"].append(ds[i, t] - ds[i, s])
            rows["t_top"].append(dt[i, t]), rows["s_top"].append(ds[i, s])
            rows["f_rank_t"].append(int((dt[i] < dt[i, f]).sum()) + 1)
            rows["f_rank_s"].append(int((ds[i] < ds[i, f]).sum()) + 1)
    return {k: np.asarray(v) for k, v in rows.items()}


def summary(r: dict[str, np.ndarray]) -> dict[str, float]:
    one = r["t_ok"] ^ r["s_ok"]
    pick = lambda t_value, s_value: np.where(r["t_ok"], t_value, s_value)[one]  # noqa: E731
    right, wrong = pick(r["t_margin"], r["s_margin"]), pick(r["s_margin"], r["t_margin"])
    right_scale = pick(np.median(r["t_top"]), np.median(r["s_top"]))
    wrong_scale = pick(np.median(r["s_top"]), np.median(r["t_top"]))
    third = ~(r["f_is_t"] | r["f_is_s"])[one]
    median = lambda x: float(np.median(x)) if len(x) else float("nan")  # noqa: E731
    return {
        "queries": len(r["t_ok"]),
        "teacher": 100 * r["t_ok"].mean(),
        "student": 100 * r["s_ok"].mean(),
        "fused": 100 * r["f_ok"].mean(),
        "one_right": int(one.sum()),
        "follows_right": 100 * pick(r["f_is_t"], r["f_is_s"]).mean(),
        "follows_wrong": 100 * pick(r["f_is_s"], r["f_is_t"]).mean(),
        "third": 100 * third.mean(),
        # the fused sum prefers the right half's top-1 to the wrong half's iff right > wrong
        "right_margin_larger": 100 * (right > wrong).mean(),
        "right_half_margin": median(right / right_scale),
        "wrong_half_margin": median(wrong / wrong_scale),
        "third_rank_teacher": median(r["f_rank_t"][one][third]),
        "third_rank_student": median(r["f_rank_s"][one][third]),
    }


def main(argv: list[str]) -> None:
    if len(argv) < 3:
        raise SystemExit(__doc__.split("\n\n")[1])
    torch.set_num_threads(1)
    prepared, env = Path(argv[0]), argv[1]
    head = None
    for twin in argv[2:]:
        row = summary(query_rows(*embed(Path(twin), prepared, env)))
        if head is None:
            head = list(row)
            print(f"{env}: Recall@1 and shares in %, margins relative to each half's median "
                  "squared top-1 distance")  # fmt: skip
            print("| run | " + " | ".join(head) + " |\n|" + "---|" * (len(head) + 1))
        print(f"| {twin} | " + " | ".join(f"{row[k]:.3g}" for k in head) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
