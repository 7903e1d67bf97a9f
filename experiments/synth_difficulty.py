"""Backs docs/benchmarks.md, "Synthetic benchmark: is it a real problem?": chance and a handcrafted
descriptor stay far below a trained model.

Is the synthetic benchmark a real problem? Recall@1 of chance and of a handcrafted descriptor.

Usage: python experiments/synth_difficulty.py [--preset small]
Generates (or reuses) data/synth-PRESET, prepares it, and prints a Markdown table per
environment: random descriptors (chance), and the ring-height descriptor (training-free).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from clpr.eval.baselines import evaluate_baseline


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--preset", default="small")
    parser.add_argument("--data", default="data")
    parser.add_argument(
        "--untrained",
        nargs="*",
        default=["minkloc3d", "pointnetvlad"],
        help="backbones whose randomly initialised network is also scored",
    )
    args = parser.parse_args()
    root = Path(args.data) / f"synth-{args.preset}"
    prepared = Path(args.data) / f"synth-{args.preset}-prepared"
    clpr = [sys.executable, "-m", "clpr.cli"]
    subprocess.run([*clpr, "synth", "--preset", args.preset, "--out", root], check=True)
    subprocess.run([*clpr, "prepare", "synth", root, "--out", prepared, "--reuse"], check=True)
    rows = {}
    descriptors = ["random", "ring_height"] + [f"untrained:{b}" for b in args.untrained]
    for descriptor in descriptors:
        start = time.perf_counter()
        rows[descriptor] = {r.env: r for r in evaluate_baseline(prepared, descriptor)}
        print(f"{descriptor}: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    extra = "".join(f" untrained {b} R@1 |" for b in args.untrained)
    print(
        f"| environment | style | database places | queries | random R@1 | ring-height R@1 |"
        f"{extra}\n|" + "---|" * (6 + len(args.untrained))
    )
    for env, r in rows["ring_height"].items():
        cells = "".join(f" {rows[f'untrained:{b}'][env].recall_at_1:.1f} |" for b in args.untrained)
        print(
            f"| {env} | {r.style} | {r.database_size:.0f} | {r.num_queries} | "
            f"{rows['random'][env].recall_at_1:.1f} | {r.recall_at_1:.1f} |{cells}"
        )


if __name__ == "__main__":
    main()
