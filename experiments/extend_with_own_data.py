"""Backs docs/your-own-data.md, "4. Extend the model with the new place": a run extended with a
scan folder learns it and keeps the old places.

A trained run extended with "your own" data: one more synthetic world written out as a folder of
scans with a TUM trajectory (what a rosbag export and a SLAM system give), prepared by
``clpr prepare scans`` and added as a fifth continual step with ``clpr train --extend``.

    python experiments/extend_with_own_data.py --prepared data/synth-small-prepared --runs \\
        runs/sweeps/table2-seeds-synth/minkloc3d/{kdf,fine-tuning}/seed0

Prints, per run, the recall matrix before and after and what each old environment lost in the
new step. The run folders and the prepared folder given are only read (the new environment is
added to a copy).
"""

from __future__ import annotations

import argparse
import csv
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

from clpr import machine

ROOT = Path(__file__).resolve().parents[1]
TRAIN = "import sys, torch; torch.set_num_threads(1); from clpr.cli import main; main()"


def export_world(world: Path, env: str, out: Path) -> None:
    """Each run of a generated environment as ``out/<run>/scans/<seconds>.bin`` plus a TUM
    ``trajectory.txt`` (x = easting, y = northing, z up) and the environment's settings."""
    from clpr.data.layout import read_layout

    layout = read_layout(world / env)
    runs = [(r, layout.train_folder, layout.train_csv) for r in layout.train_runs]
    runs += [(r, layout.test_folder, layout.test_csv) for r in layout.test_runs]
    for run, folder, locations in runs:
        scans = out / run / "scans"
        scans.mkdir(parents=True)
        rows = list(csv.DictReader((world / env / run / locations).open()))
        lines = ["# timestamp tx ty tz qx qy qz qw"]
        for row in rows:
            seconds = int(row["timestamp"]) / 1e6
            shutil.copy(world / env / run / folder / f"{row['timestamp']}.bin",
                        scans / f"{seconds:.6f}.bin")  # fmt: skip
            lines.append(f"{seconds:.6f} {row['easting']} {row['northing']} 0 0 0 0 1")
        (out / run / "trajectory.txt").write_text("\n".join(lines) + "\n")
    th = layout.thresholds
    settings = {"style": layout.eval_style, "train": list(layout.train_runs),
                "test": list(layout.test_runs), "train_positive_m": th.train_positive_m,
                "train_negative_m": th.train_negative_m, "test_m": th.test_m,
                "time_window_s": th.time_window_s}  # fmt: skip
    import yaml

    (out / "environment.yaml").write_text(yaml.safe_dump(settings, sort_keys=False))


def clpr(*args: str) -> None:
    subprocess.run([sys.executable, "-c", TRAIN, *map(str, args)], check=True)


def matrix_text(folder: Path) -> str:
    from clpr.run import RunFolder

    m = RunFolder(folder).recall()
    head = "| step | " + " | ".join(m["environments"]) + " |"
    rows = [head, "|---" * (len(m["environments"]) + 1) + "|"]
    for name, row in zip(m["steps"], m["recall_at_1"]):
        rows.append(
            f"| {name} | " + " | ".join("" if v is None else f"{v:.1f}" for v in row) + " |"
        )
    metrics = RunFolder(folder).metrics()
    rows.append(f"\nmR@1 {metrics['mean_recall_at_1']:.2f}, F {metrics['forgetting']:.2f}")
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", type=Path, required=True)
    parser.add_argument("--prepared", type=Path, required=True)
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "extend-own-data")
    parser.add_argument("--env", default="newtown", help="the new environment's name")
    parser.add_argument("--world", default="campus", help="which synthetic style to generate")
    parser.add_argument(
        "--seed", type=int, default=7, help="its world's seed (not the benchmark's)"
    )
    args = parser.parse_args()
    from clpr.synth.generate import generate

    work = args.work
    world, scans, prepared = work / "world", work / f"{args.env}-scans", work / "prepared"
    if not (world / "benchmark.json").is_file():
        generate(world, "small", seed=args.seed, envs=[args.world], force=True, progress=False)
    if not scans.is_dir():
        export_world(world, args.world, scans)
    if not prepared.is_dir():
        shutil.copytree(args.prepared, prepared)
        clpr("prepare", "scans", scans, "--env", args.env, "--out", prepared, "--add")
    for run in args.runs:
        out = work / f"{run.parent.name}-{run.name}+{args.env}"
        if not (out / "recall_matrix.json").is_file():
            clpr("train", "--extend", run, "--env", args.env, "--out", out, "--prepared",
                 prepared, "--force")  # fmt: skip
        print(f"\n## {run}\n\nbefore:\n\n{matrix_text(run)}\n\nafter:\n\n{matrix_text(out)}")
        print("\n" + lost_text(out))
    print(f"\nmachine: {machine.describe(torch.device('cpu'))}")


def lost_text(folder: Path) -> str:
    """What each environment trained before lost in the new step (its last row minus the one
    before, points of Recall@1)."""
    from clpr.run import RunFolder

    m = RunFolder(folder).recall()
    before, after = (np.array([np.nan if v is None else v for v in row], float)
                     for row in m["recall_at_1"][-2:])  # fmt: skip
    old = [e for e in m["trained"][:-1]]
    parts = [f"{e} {after[m['environments'].index(e)] - before[m['environments'].index(e)]:+.1f}"
             for e in old]  # fmt: skip
    return "change in the new step: " + ", ".join(parts)


if __name__ == "__main__":
    main()
