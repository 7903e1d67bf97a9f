"""Time of `clpr prepare` per 1 000 scans, for each real dataset's reader.

Usage: python benchmarks/prepare_speed.py [--scans 1000] [--workers 2] [--out /tmp/clpr-prep]

Raw-sensor datasets (MulRan, KITTI) are timed on raw scans simulated by the synthetic benchmark's
ray caster with full sensor reach (80 m), written in the real formats: Ouster OS1-64 (campus
world) as MulRan ``Ouster/*.bin`` + ``scan_poses.csv``, Velodyne HDL-64 (suburb world) as KITTI
``velodyne/*.bin`` + ``times.txt`` + ``poses/XX.txt``. Their point counts are printed: real
scans have about 65k (OS1-64) and 120k (HDL-64) points, and the conversion time grows with them.
Oxford / In-house are read in place (CSV + tuples only), timed on PointNetVLAD-format clouds.
Wild-Places: the same simulated Ouster scans as submaps of Venman's four sequences (half in
training places, half in test region P3). HeLiPR: scans cut to 8 192 points (the size of
HeLiPR-Place-Recognition's validation scans), one sensor, Roundabout01-02 training and
Town01-02 test with its overlap matrix; the matrix's reading is timed apart on an N x N text
file (``--matrix N``; it grows as N squared: a real location has ~19 k rows).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _sensor_scans(env: str, n: int, seed: int = 0):
    """n raw (M, 4) float32 scans of ``env`` with full sensor reach, and their (x, y)."""
    from clpr.synth.environments import get_environment
    from clpr.synth.generate import _env_rng, build_environment
    from clpr.synth.presets import get_preset
    from clpr.synth.sensors import simulate, to_local

    ctx, jobs, _ = build_environment(get_environment(env), get_preset("small"), seed)
    run = ctx.runs[jobs[0].run_index]
    for k in range(n):
        job = jobs[k % len(jobs)]
        rng = _env_rng(seed, env, 99, k)
        points, centre, heading = simulate(
            ctx.sensor,
            run.world,
            ctx.base.route,
            job.s,
            run.lane,
            80.0,
            rng=rng,
            dropout=run.dropout,
        )
        local = to_local(points, centre, ctx.sensor.height_m, heading, 0.0, 0.0)
        xyzi = np.column_stack([local[:, :3], rng.uniform(0, 1, len(local))]).astype("<f4")
        yield xyzi, centre[:2]


def write_mulran(root: Path, n: int) -> list[int]:
    sizes = []
    for r, count in (("01", n // 2), ("02", n // 4), ("03", n - n // 2 - n // 4)):
        run = root / "DCC" / f"DCC{r}"
        (run / "Ouster").mkdir(parents=True)
        rows = []
        for k, (scan, xy) in enumerate(_sensor_scans("campus", count, seed=int(r))):
            t = 1_567_000_000_000_000_000 + k * 100_000_000
            scan.tofile(run / "Ouster" / f"{t}.bin")
            rows.append(f"{t},1,0,0,{xy[0]},0,1,0,{xy[1]},0,0,1,0")
            sizes.append(len(scan))
        (run / "scan_poses.csv").write_text("\n".join(rows) + "\n")
    return sizes


def write_kitti(root: Path, n: int) -> list[int]:
    seq = root / "sequences" / "00"
    (seq / "velodyne").mkdir(parents=True)
    (root / "poses").mkdir()
    sizes, poses = [], []
    for k, (scan, xy) in enumerate(_sensor_scans("suburb", n)):
        scan.tofile(seq / "velodyne" / f"{k:06d}.bin")
        poses.append(f"1 0 0 {xy[0]} 0 1 0 0 0 0 1 {xy[1]}")
        sizes.append(len(scan))
    (seq / "times.txt").write_text("".join(f"{0.1 * k:.6e}\n" for k in range(n)))
    (root / "poses" / "00.txt").write_text("\n".join(poses) + "\n")
    return sizes


def write_oxford(root: Path, n: int) -> None:
    from clpr.data import pointnetvlad as pnv

    rng = np.random.default_rng(0)
    for r in range(2):
        run = f"2014-05-{10 + r}-12-00-00"
        for folder, csv, count in (
            ("pointcloud_20m_10overlap", "pointcloud_locations_20m_10overlap.csv", n // 4),
            ("pointcloud_20m", "pointcloud_locations_20m.csv", n // 4),
        ):
            (root / "oxford" / run / folder).mkdir(parents=True, exist_ok=True)
            stamps = np.arange(count) * 1_000_000 + 1_400_000_000_000_000
            pos = np.column_stack(
                [5735712.0 - 1000 + 4 * np.arange(count), np.full(count, 620084.0)]
            )
            for t in stamps:
                pnv.write_cloud(
                    root / "oxford" / run / folder / f"{t}.bin", rng.uniform(-1, 1, (4096, 3))
                )
            pnv.write_locations(root / "oxford" / run / csv, stamps, pos)


def write_wildplaces(root: Path, n: int) -> list[int]:
    per, sizes = n // 4, []
    for q, seq in enumerate(("01", "02", "03", "04")):
        folder = root / f"V-{seq}"
        (folder / "Clouds_downsampled").mkdir(parents=True)
        rows = ["%time,x,y,z,qx,qy,qz,qw"]
        for k, (scan, _) in enumerate(_sensor_scans("campus", per, seed=q)):
            t = f"{1_624_000_000 + 0.5 * k:.6f}"
            x, y = (300.0 + k, 100.0) if k < per // 2 else (k - per // 2 - 50.0, 0.0)
            scan.tofile(folder / "Clouds_downsampled" / f"{t}.bin")
            rows.append(f"{t},{x},{y},0,0,0,0,1")
            sizes.append(len(scan))
        (folder / "submap_poses.csv").write_text("\n".join(rows) + "\n")
    return sizes


def write_helipr(root: Path, n: int) -> None:
    per, xy_all = n // 4, []
    for location in ("Roundabout", "Town"):
        for q, seq in enumerate(("01", "02")):
            folder = root / "data_validation" / f"{location}{seq}-Ouster"
            (folder / "LiDAR").mkdir(parents=True)
            rows = ["timestamp,x,y,z,qx,qy,qz,qw"]
            rng = np.random.default_rng(q)
            for k, (scan, _) in enumerate(_sensor_scans("campus", per, seed=10 + q)):
                t = 1_690_000_000_000_000_000 + k * 500_000_000
                keep = rng.choice(len(scan), 8192, replace=len(scan) < 8192)
                scan[keep].tofile(folder / "LiDAR" / f"{t}.bin")
                rows.append(f"{t},{5.0 * k},0,0,0,0,0,1")
                if location == "Town":
                    xy_all.append((5.0 * k, 0.0))
            (folder / "trajectory.csv").write_text("\n".join(rows) + "\n")
    write_matrix(root / "data_overlap" / "overlap_matrix_validation_Town.txt", np.array(xy_all))


def write_matrix(path: Path, xy: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as handle:
        for row in xy:
            overlap = np.clip(1.0 - np.linalg.norm(xy - row, axis=1) / 10.0, 0.0, 1.0)
            handle.write(" ".join(f"{v:.6f}" for v in overlap) + "\n")


def matrix_read_s(folder: Path, size: int) -> float:
    from clpr.data.overlap import read_overlap_rows

    path = folder / "matrix.txt"
    write_matrix(path, np.column_stack([np.arange(size) * 5.0, np.zeros(size)]))
    start = time.perf_counter()
    read_overlap_rows(path, size, np.arange(size))
    return time.perf_counter() - start


def timed(argv: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "clpr.cli", *argv], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scans", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("/tmp/clpr-prepare-bench"))
    parser.add_argument("--datasets", default="mulran,kitti,oxford,wildplaces,helipr")
    parser.add_argument("--matrix", type=int, default=4000, help="overlap rows to time reading")
    args = parser.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    n, w = args.scans, str(args.workers)
    rows, chosen = [], args.datasets.split(",")
    out = args.out
    if "mulran" in chosen:
        sizes = write_mulran(out / "MulRan", n)
        s = timed(["prepare", "mulran", str(out / "MulRan"), "--env", "DCC", "--out",
                   str(out / "mulran-prepared"), "--workers", w])  # fmt: skip
        rows.append(("mulran (OS1-64, raw)", n, int(np.mean(sizes)), s))
    if "kitti" in chosen:
        sizes = write_kitti(out / "kitti", n)
        s = timed(["prepare", "kitti", str(out / "kitti"), "--seq", "00", "--out",
                   str(out / "kitti-prepared"), "--workers", w])  # fmt: skip
        rows.append(("kitti (HDL-64, raw)", n, int(np.mean(sizes)), s))
    if "oxford" in chosen:
        write_oxford(out / "bd", n)
        s = timed(["prepare", "oxford", str(out / "bd"), "--out", str(out / "ox-prepared")])
        rows.append(("oxford (PointNetVLAD, in place)", n, 4096, s))
    if "wildplaces" in chosen:
        sizes = write_wildplaces(out / "wildplaces", n)
        s = timed(["prepare", "wildplaces", str(out / "wildplaces"), "--env", "Venman", "--out",
                   str(out / "wp-prepared"), "--workers", w])  # fmt: skip
        rows.append(("wildplaces (submaps, raw)", len(sizes), int(np.mean(sizes)), s))
    if "helipr" in chosen:
        write_helipr(out / "helipr", n)
        s = timed(["prepare", "helipr", str(out / "helipr"), "--sensors", "Ouster", "--out",
                   str(out / "he-prepared"), "--workers", w])  # fmt: skip
        rows.append(("helipr (8 192-point scans)", n // 4 * 4, 8192, s))
        secs = matrix_read_s(out, args.matrix)
        print(f"overlap matrix {args.matrix} x {args.matrix}: read in {secs:.1f} s "
              f"(x {(19_000 / args.matrix) ** 2:.0f} for a 19 k-row location)")  # fmt: skip
    print(f"| dataset | scans | points per raw scan | wall s | s per 1 000 scans |  (workers {w})")
    print("|---|---|---|---|---|")
    for name, count, points, secs in rows:
        print(f"| {name} | {count} | {points} | {secs:.1f} | {secs / count * 1000:.1f} |")


if __name__ == "__main__":
    main()
