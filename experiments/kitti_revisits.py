"""Backs docs/datasets.md, "KITTI odometry": clpr's revisit counts against LoGG3D-Net's.

KITTI revisit counts as clpr evaluates them, against LoGG3D-Net's.

Usage: python experiments/kitti_revisits.py ROOT [--seq 00 02 05 06 07 08]
           [--position camera|velodyne] [--assume-hz 10] [--logg3d-json is_revisit_D-3_T-30.json]

ROOT holds ``sequences/<seq>/poses.txt`` (SemanticKITTI) or ``poses/<seq>.txt`` (odometry), with
``sequences/<seq>/times.txt`` (``--assume-hz`` instead when a copy has no times) and ``calib.txt``
for ``--position velodyne``. Positions come from ``clpr.datasets.kitti.positions_from`` (the code
``clpr prepare kitti`` uses), revisits from ``clpr.eval.retrieval.revisit_flags`` with the KITTI
thresholds (3 m inclusive, database >= 30 s older plus the first newer scan). No scans needed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from clpr.data.convert import read_number_table
from clpr.data.layout import KITTI_THRESHOLDS
from clpr.datasets.kitti import pose_file, positions_from
from clpr.eval.retrieval import revisit_flags

# LoGG3D-Net's config/kitti_tuples/is_revisit_D-3_T-30.json: true revisits per sequence
LOGG3D_REVISITS = {"00": 777, "02": 296, "05": 425, "06": 268, "07": 28, "08": 321}


def sequence_flags(root: Path, seq: str, position: str, assume_hz: float | None):
    path, source = pose_file(root, seq)
    _, poses = read_number_table(path, 12, "3x4 camera pose")
    seq_dir = root / "sequences" / seq
    if (seq_dir / "times.txt").is_file():
        _, times = read_number_table(seq_dir / "times.txt", 1, "scan time (s)")
        t, how_t = times[:, 0], "times.txt"
    elif assume_hz:
        t, how_t = np.arange(len(poses)) / assume_hz, f"assumed {assume_hz:g} Hz"
    else:
        raise SystemExit(f"{seq_dir / 'times.txt'}: not found (pass --assume-hz to assume a rate)")
    xy, stamps, how = positions_from(poses, t, seq_dir, position, source)
    th = KITTI_THRESHOLDS
    flags = revisit_flags(xy, stamps / 1e6, th.test_m, th.time_window_s, th.test_inclusive)
    return flags, f"{how}, {how_t}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("root", type=Path)
    parser.add_argument("--seq", nargs="*", default=list(LOGG3D_REVISITS))
    parser.add_argument("--position", default="camera", choices=["camera", "velodyne"])
    parser.add_argument("--assume-hz", type=float, default=None)
    parser.add_argument("--logg3d-json", type=Path, default=None)
    args = parser.parse_args()
    reference = json.loads(args.logg3d_json.read_text()) if args.logg3d_json else None
    print(
        f"| seq | scans | clpr revisits ({args.position}) | LoGG3D-Net | agree per scan | source |"
    )
    print("|---|---|---|---|---|---|")
    for seq in args.seq:
        flags, how = sequence_flags(args.root, seq, args.position, args.assume_hz)
        agree = "–"
        if reference is not None and seq in reference:
            theirs = np.asarray(reference[seq], bool)
            if len(theirs) == len(flags):
                agree = f"{int((theirs == flags).sum())}/{len(flags)}"
        print(
            f"| {seq} | {len(flags)} | {int(flags.sum())} | {LOGG3D_REVISITS.get(seq, '–')} | "
            f"{agree} | {how} |"
        )


if __name__ == "__main__":
    main()
