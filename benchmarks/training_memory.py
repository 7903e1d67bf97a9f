"""Training memory per backbone: the activations autograd keeps per cloud for the backward pass.

Usage: python benchmarks/training_memory.py [--clouds 8] [--memory-gib 24]
Measures ``clpr.engine.footprint.saved_bytes_per_cloud`` (what the engine checks before training)
on real `small` test scans (4096 points; sparse backbones depend on the occupied voxels, so
random points would overstate them), in pairs as the engine does, and the largest batch that
fits in ``--memory-gib`` with the engine's peak factor.
"""

from __future__ import annotations

import argparse
import time

import torch
from backbones import BACKBONES, load_clouds

from clpr.engine import footprint
from clpr.models.build import build_backbone


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clouds", type=int, default=8, help="scans measured, in pairs")
    parser.add_argument("--memory-gib", type=float, default=24.0)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    clouds = load_clouds(args.clouds)
    print(
        "| backbone | saved MiB/cloud (min–max over pairs) | probe s | batch fitting "
        f"{args.memory_gib:g} GiB |"
    )
    print("|---|---|---|---|")
    for name in BACKBONES:
        torch.manual_seed(0)
        model = build_backbone(name)
        start = time.perf_counter()
        step = footprint.PROBE_CLOUDS  # as many clouds per probe as the engine uses
        sizes = [
            footprint.saved_bytes_per_cloud(model, clouds[i : i + step]) / 2**20
            for i in range(0, len(clouds), step)
        ]
        seconds = (time.perf_counter() - start) / len(sizes)
        fits = int(args.memory_gib * 1024 / (footprint.PEAK_OVER_SAVED * max(sizes)))
        print(f"| {name} | {min(sizes):.1f}–{max(sizes):.1f} | {seconds:.2f} | {fits} |")


if __name__ == "__main__":
    main()
