"""What a learning-curve point costs a fusing run (KDF): seconds to evaluate one environment
when the frozen teacher must describe it and when the step's descriptor cache answers for it
(every curve point after a step's first, and the step's own evaluation).

Usage: python benchmarks/curve_cost.py RUN_DIR [--step 2] [--environment campus]
       [--prepared data/synth-small-prepared] [--threads 1] [--repeats 3]

RUN_DIR: a finished fusing run; its checkpoint of ``--step`` holds the model and the teacher
of that step. The two cases alternate ``--repeats`` times so that machine drift hits both; the
median is reported, with the Recall@1 of both (the same bits: they must agree).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import torch

from clpr.engine.descriptors import DescriptorCache
from clpr.engine.environments import load_environments
from clpr.engine.evaluation import Evaluation
from clpr.place import PlaceRecognizer
from clpr.run import RunFolder


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run", type=Path)
    parser.add_argument("--step", type=int, default=2)
    parser.add_argument("--environment", default="campus")
    parser.add_argument("--prepared", type=Path, default=Path("data/synth-small-prepared"))
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rec = PlaceRecognizer.from_run(args.run, args.step, device="cpu")
    if rec.teacher is None:
        raise SystemExit(f"{args.run}: step {args.step} has no teacher (not a continual step)")
    cfg, protocol = RunFolder(args.run).definition()
    env = load_environments(protocol, args.prepared)[args.environment]
    evaluation = Evaluation(rec.method, torch.device("cpu"), cfg.eval.batch)
    seconds = {"teacher runs": [], "cache answers": []}
    recall = {}
    for _ in range(args.repeats):
        cache = DescriptorCache()  # a new step: the teacher has described nothing yet
        for case in seconds:
            start = time.perf_counter()
            r1, _ = evaluation.environment(rec.model, rec.teacher, env, cache, remember=False)
            seconds[case].append(time.perf_counter() - start)
            recall[case] = r1
    print(f"{args.run}, step {args.step}, {args.environment}, {args.threads} thread(s)")
    print("| curve point | seconds (median) | Recall@1 |\n|---|---|---|")
    for case, values in seconds.items():
        print(f"| {case} | {statistics.median(values):.1f} | {recall[case]:.4f} |")
    if len(set(recall.values())) != 1:
        raise SystemExit("the cached teacher half changed Recall@1: it must be the same bits")


if __name__ == "__main__":
    main()
