"""Backs docs/results.md, "When a claim of the paper fails" (Table V, fusion): the student adds
little where it keeps the teacher's ranking.

How much the student adds to the teacher in KDF's fused descriptor, from recorded outcomes.

Usage: python experiments/fusion_complementarity.py FUSED_RUN UNFUSED_TWIN [FUSED_RUN TWIN ...]
  e.g. (docs/results.md, L_RKD beside L_DKD and fusion),
  R=runs/sweeps/kdf-memory-share-plateau-synth/minkloc3d:
  $R/kdf--share-0.1/seed1 $R/base---rkd---dkd--share-0.1/seed1
  $R/base---dkd---fusion--share-0.1/seed1 $R/base---dkd--share-0.1/seed1

A fused row (retrieval with teacher(x) (+) model(x)) and its unfused twin train the same steps,
so after the last step N the twin's step-N outcomes are the student's alone, its step-(N-1)
outcomes the teacher's alone (the teacher is the previous step's model), and the fused row's
step-N outcomes the fused descriptor's. For every environment learnt before step N, each
query's top-1 outcome (``retrieval/step_N/<env>.npz``, written by every evaluation) is compared
query by query: how often teacher and student are both right, only one of them is, how often
the fused descriptor is right where only one half was, and each half's median descriptor
distance to its top-1 (the fused distance follows the half whose distances are larger), and,
where exactly one half is right, whether the fused top-1 is the right half's, the wrong half's
or a third scan that neither half ranks first. A
student that keeps the teacher's ranking is right where the teacher is: the halves then agree
and fusion has little to add.
Nothing is trained or embedded; it reads run folders (those of the machine that trained them).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from clpr.eval.outcomes import CORRECT, NO_MATCH
from clpr.run import RunFolder
from clpr.run.retrieval import load_record


def outcomes(run: Path, step: int, env: str):
    path = run / "retrieval" / f"step_{step}" / f"{env}.npz"
    if not path.is_file():
        raise SystemExit(f"{path}: no retrieval record (the run did not evaluate {env} there)")
    return load_record(path).outcomes


def aligned(*sets) -> None:
    first = sets[0]
    for other in sets[1:]:
        same = all(np.array_equal(getattr(first, k), getattr(other, k))
                   for k in ("query_run", "query", "db_run"))  # fmt: skip
        if not same:
            raise SystemExit("the runs' retrieval records enumerate other queries: not one "
                             "evaluation set")  # fmt: skip


def share(right: np.ndarray, where: np.ndarray) -> float:
    return 100 * float(right[where].mean()) if where.any() else float("nan")


def follows_which(teacher, student, fused, counted, teacher_right) -> dict[str, np.ndarray]:
    """Per counted query, whether the fused top-1 is the right half's top-1, the wrong half's,
    or a third scan (neither half's first), for queries where exactly one half is right."""
    tm, sm, fm = (x.match[counted] for x in (teacher, student, fused))
    right, wrong = np.where(teacher_right, tm, sm), np.where(teacher_right, sm, tm)
    return {"right": fm == right, "wrong": fm == wrong, "third": (fm != tm) & (fm != sm)}


def compare(fused_run: Path, twin_run: Path) -> list[dict]:
    recall = RunFolder(twin_run).recall()
    last = len(recall["steps"])
    rows = []
    for env in recall["trained"][: last - 1]:  # the environments learnt before the last step
        teacher, student = outcomes(twin_run, last - 1, env), outcomes(twin_run, last, env)
        fused = outcomes(fused_run, last, env)
        aligned(teacher, student, fused)
        counted = teacher.outcome != NO_MATCH
        t, s, f = (x.outcome[counted] == CORRECT for x in (teacher, student, fused))
        one = t ^ s
        follows = follows_which(teacher, student, fused, counted, t)
        rows.append({
            "env": env, "queries": int(counted.sum()), "teacher": 100 * t.mean(),
            "student": 100 * s.mean(), "fused": 100 * f.mean(), "both": 100 * (t & s).mean(),
            "only_teacher": 100 * (t & ~s).mean(), "only_student": 100 * (~t & s).mean(),
            "fused_where_one": share(f, one), "fused_where_only_teacher": share(f, t & ~s),
            "fused_where_only_student": share(f, ~t & s),
            **{f"fused_follows_{k}_where_one": share(v, one) for k, v in follows.items()},
            "teacher_top1_distance": float(np.median(teacher.descriptor_distance[counted])),
            "student_top1_distance": float(np.median(student.descriptor_distance[counted])),
        })  # fmt: skip
    return rows


def main(argv: list[str]) -> None:
    if len(argv) < 2 or len(argv) % 2:
        raise SystemExit(__doc__.split("\n\n")[1])
    head = ("env", "queries", "teacher", "student", "fused", "both", "only_teacher",
            "only_student", "fused_where_one", "fused_where_only_teacher",
            "fused_where_only_student", "fused_follows_right_where_one",
            "fused_follows_wrong_where_one", "fused_follows_third_where_one",
            "teacher_top1_distance",
            "student_top1_distance")  # fmt: skip
    for fused_run, twin_run in zip(argv[::2], argv[1::2]):
        print(f"\n{fused_run} (twin {twin_run}), Recall@1 and shares of queries in %")
        print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
        for row in compare(Path(fused_run), Path(twin_run)):
            cells = [row["env"], str(row["queries"])] + [f"{row[k]:.3g}" for k in head[2:]]
            print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
