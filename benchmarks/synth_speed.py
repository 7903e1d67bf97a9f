"""Generation speed of the synthetic benchmark, per environment (scans/s on this machine).

Usage: python benchmarks/synth_speed.py [--preset small] [--scans 40]
Single-process rate per environment (simulate + preprocess, no disk), then the end-to-end rate of
`generate` with 2 worker processes (including writing the .bin files).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from clpr.synth.environments import ENVIRONMENTS
from clpr.synth.generate import build_environment, generate, simulate_job
from clpr.synth.presets import get_preset


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--preset", default="small")
    parser.add_argument("--scans", type=int, default=40)
    args = parser.parse_args()
    preset = get_preset(args.preset)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    print("| environment | sensor | scans/s (1 process) |\n|---|---|---|")
    threadpool_limits(1)  # as the generator's workers run
    for name, spec in ENVIRONMENTS.items():
        ctx, jobs, _ = build_environment(spec, preset, 0)
        picks = jobs[:: max(1, len(jobs) // args.scans)][: args.scans]
        simulate_job(ctx, picks[0], 0)  # warm-up
        start = time.perf_counter()
        for job in picks:
            simulate_job(ctx, job, 0)
        rate = len(picks) / (time.perf_counter() - start)
        print(f"| {name} | {spec.sensor.name} | {rate:.1f} |")
    print(
        f"\nend to end, `generate(preset={args.preset}, workers=2)`, including .bin writes and "
        f"previews:\n\n| environment | scans | wall s | scans/s |\n|---|---|---|---|"
    )
    total_scans = total_wall = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for name in ENVIRONMENTS:
            start = time.perf_counter()
            manifest = generate(
                Path(tmp) / name, args.preset, envs=[name], workers=2, progress=False
            )
            wall = time.perf_counter() - start
            scans = manifest["scans"][name]
            total_scans, total_wall = total_scans + scans, total_wall + wall
            print(f"| {name} | {scans} | {wall:.1f} | {scans / wall:.1f} |")
    print(f"| all | {total_scans:.0f} | {total_wall:.1f} | {total_scans / total_wall:.1f} |")


if __name__ == "__main__":
    main()
