"""What a run's descriptor costs a deployed map: describe ms per scan, descriptor width and bytes
per place, and training seconds per protocol step, for finished runs (e.g. KDF with full fusion
against kdf-compact).

Usage: python benchmarks/fusion_cost.py RUN_DIR [RUN_DIR ...] [--threads 1] [--scans 128]
       [--repeats 3] [--batch 32]

Describing alternates between the runs, ``--repeats`` times, so that machine drift hits all of
them; the median is reported. Bytes per place: the descriptor as float32, what a map stores per
place (``clpr.place.PlaceDatabase`` keeps float32). Training seconds: the run's scalars.csv.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from backbones import load_clouds  # noqa: E402

from clpr.place import PlaceRecognizer  # noqa: E402


def step_seconds(run: Path) -> dict[int, float]:
    totals: dict[int, float] = {}
    with open(run / "scalars.csv", newline="") as f:
        for row in csv.DictReader(f):
            step = int(row["step"])
            totals[step] = totals.get(step, 0.0) + float(row["seconds"])
    return totals


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--scans", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--batch", type=int, default=32)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    clouds = load_clouds(args.scans).numpy()
    recognizers = {run: PlaceRecognizer.from_run(run, device="cpu") for run in args.runs}
    times: dict[Path, list[float]] = {run: [] for run in args.runs}
    width = {}
    for rec in recognizers.values():
        rec.describe(clouds[: args.batch], args.batch)  # warm-up
    for _ in range(args.repeats):
        for run, rec in recognizers.items():
            start = time.perf_counter()
            out = rec.describe(clouds, args.batch)
            times[run].append((time.perf_counter() - start) / len(clouds) * 1e3)
            width[run] = out.shape[1]
    print("| run | method | describe ms/scan | width | bytes/place | training s per step |")
    print("|---|---|---|---|---|---|")
    for run in args.runs:
        method = recognizers[run].meta.get("method", "?") if recognizers[run].meta else "?"
        steps = step_seconds(run)
        per_step = " / ".join(f"{steps[k]:.0f}" for k in sorted(steps))
        print(
            f"| {run} | {method} | {statistics.median(times[run]):.1f} | {width[run]} | "
            f"{4 * width[run]} | {per_step} |"
        )


if __name__ == "__main__":
    main()
