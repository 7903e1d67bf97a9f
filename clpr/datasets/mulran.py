"""``clpr prepare mulran ROOT --env DCC --env Riverside``: raw MulRan, converted.

Expected tree (the MulRan download; the run folder may be ``01``, ``DCC01`` or ``DCC_01``, the
environment folder any case of ``DCC`` / ``Riverside`` — InCloud's scripts disagree on
``RiverSide``)::

    ROOT/DCC/DCC01/Ouster/<timestamp_ns>.bin     float32 (x, y, z, intensity) rows
    ROOT/DCC/DCC01/scan_poses.csv                one row per scan: timestamp_ns + 3x4 pose
      or ROOT/DCC/DCC01/global_pose.csv          MulRan's pose stream, interpolated at scans
    ROOT/DCC/DCC02/...   ROOT/DCC/DCC03/...

Each scan: range 0.1-80 m, RANSAC ground removal, crop to 25 m, voxel downsampling to <= 4096
points and padding to exactly 4096, centred and divided by max |coordinate| into [-1, 1]
(``clpr.data.preprocess``; InCloud's script divides by 1000 instead, anchors.md §2). Training
tuples from run 01 (10 m / 20 m); single-session evaluation of runs 02 and 03 (10 m, 90 s).
Positions: [northing, easting] = the pose's (x, y), as InCloud's ``pd_northing_easting.csv``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from clpr.data.convert import (
    CLOUD_FOLDER,
    LOCATIONS_CSV,
    RawScan,
    convert_run,
    read_number_table,
)
from clpr.data.layout import MULRAN_THRESHOLDS, EnvironmentLayout
from clpr.data.prepare import (
    PreparedEnvironment,
    PrepareRequest,
    chosen_environments,
    prepare_environment,
    resolve_options,
)
from clpr.data.preprocess import INCLOUD_PREPROCESS, RAW_SCAN_PREPROCESS
from clpr.errors import ClprError
from clpr.registry import register

ENVIRONMENTS = {"dcc": "DCC", "riverside": "Riverside"}
TRAIN_RUN, TEST_RUNS = "01", ("02", "03")
# InCloud's pre-process.py drops this scan (a corrupted DCC capture).
KNOWN_BAD_SCANS = {"1567496784952532897"}
EXPECTED = "ROOT/<DCC|Riverside>/<run 01..03>/Ouster/*.bin with scan_poses.csv or global_pose.csv"


def _env_dir(root: Path, env: str) -> Path:
    matches = [p for p in Path(root).iterdir() if p.is_dir() and p.name.lower() == env]
    if not matches:
        raise ClprError(f"{root}/{ENVIRONMENTS[env]}: not found; expected {EXPECTED}")
    return matches[0]


def _run_dir(env_dir: Path, run: str) -> Path:
    found = [p for p in env_dir.iterdir() if p.is_dir() and re.fullmatch(rf"\D*_?{run}", p.name)]
    if not found:
        raise ClprError(f"{env_dir}: no folder for run {run} (e.g. {env_dir.name}{run}/Ouster/)")
    return sorted(found)[0]


# LoGG3D-Net's mulran_save_scan_poses.py writes, per scan, the global_pose.csv row nearest in
# time: a pose timestamp, not the scan's. Such rows are matched by order and checked by time.
ORDER_MATCH_TOLERANCE_NS = 1_000_000_000


def _scan_poses(path: Path, stamps_ns: np.ndarray, all_stamps_ns: np.ndarray) -> np.ndarray:
    """[x, y] of every scan (``stamps_ns``: the scans kept) from one pose row per scan.

    Rows stamped with the scans' own timestamps (clpr's, InCloud's) are matched by timestamp
    (InCloud assumes row i = i-th sorted scan, which silently shifts every pose when a row is
    missing); rows with other timestamps (LoGG3D-Net's) must be one per scan of the folder,
    known bad scans included, in scan order, each nearest in time to its own scan. The rows of
    known bad scans are dropped with them."""
    times, pose = read_number_table(path, 13, "timestamp + 3x4 pose", stamped=True)
    row = {int(t): k for k, t in enumerate(times)}
    missing = [t for t in stamps_ns if int(t) not in row]
    if not missing:
        bad_rows = sum(int(t) in row for t in all_stamps_ns if str(int(t)) in KNOWN_BAD_SCANS)
        if len(times) - bad_rows != len(stamps_ns):
            raise ClprError(
                f"{path}: {len(times)} pose rows for {len(stamps_ns)} scans in "
                f"{path.parent / 'Ouster'}; the pose file belongs to another scan list"
            )
        return pose[[row[int(t)] for t in stamps_ns]][:, [3, 7]]
    if len(times) == len(all_stamps_ns):  # one row per scan, in order
        _check_nearest_in_order(path, times, all_stamps_ns)
        keep = np.array([str(int(t)) not in KNOWN_BAD_SCANS for t in all_stamps_ns])
        return pose[keep][:, [3, 7]]
    raise ClprError(
        f"{path}: no pose row for scan {missing[0]}.bin ({len(missing)} of "
        f"{len(stamps_ns)} scans have none)"
    )


def _check_nearest_in_order(path: Path, times: np.ndarray, scans_ns: np.ndarray) -> None:
    """Row i must be nearest in time to scan i (no other scan strictly nearer), within the
    tolerance."""
    n = len(scans_ns)
    hi = np.clip(np.searchsorted(scans_ns, times), 0, n - 1)
    lo = np.clip(hi - 1, 0, n - 1)
    nearest_gap = np.minimum(np.abs(times - scans_ns[lo]), np.abs(times - scans_ns[hi]))
    gap = np.abs(times - scans_ns)
    wrong = np.flatnonzero((gap > nearest_gap) | (gap > ORDER_MATCH_TOLERANCE_NS))
    if len(wrong):
        i = int(wrong[0])
        raise ClprError(
            f"{path}: row {i + 1} (time {int(times[i])}) is not the pose of scan "
            f"{int(scans_ns[i])}.bin: rows stamped with other than the scans' times must be one "
            f"per scan in scan order, each within {ORDER_MATCH_TOLERANCE_NS / 1e9:g} s of its scan"
        )


def _stream_poses(path: Path, stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """([x, y] interpolated at the scans, mask of scans inside the stream's time span: no
    extrapolation)."""
    times, pose = read_number_table(path, 13, "timestamp + 3x4 pose", stamped=True)
    if np.any(np.diff(times) <= 0):
        raise ClprError(f"{path}: timestamps are not strictly increasing")
    covered = (stamps_ns >= times[0]) & (stamps_ns <= times[-1])
    if not covered.any():
        raise ClprError(f"{path}: covers none of the scans' times")
    t = (times - times[0]).astype(np.float64)
    q = (stamps_ns - times[0]).astype(np.float64)
    xy = np.stack([np.interp(q, t, pose[:, 3]), np.interp(q, t, pose[:, 7])], axis=1)
    return xy, covered


def list_raw_run(run_dir: Path) -> tuple[list[RawScan], str]:
    """The run's scans with positions, and a line saying where the poses came from."""
    ouster = run_dir / "Ouster"
    if not ouster.is_dir():
        raise ClprError(f"{ouster}: not found; expected {EXPECTED}")
    every = sorted(ouster.glob("*.bin"), key=lambda p: p.stem)
    files = [p for p in every if p.stem not in KNOWN_BAD_SCANS]
    if not files:
        raise ClprError(f"{ouster}: no .bin scans")
    try:
        all_stamps = np.array([int(p.stem) for p in every], dtype=np.int64)
    except ValueError:
        bad = next(p for p in every if not p.stem.isdigit())
        raise ClprError(f"{bad}: scan name is not a nanosecond timestamp") from None
    stamps = np.array([int(p.stem) for p in files], dtype=np.int64)
    if (run_dir / "scan_poses.csv").is_file():
        xy = _scan_poses(run_dir / "scan_poses.csv", stamps, all_stamps)
        how = "scan_poses.csv"
    elif (run_dir / "global_pose.csv").is_file():
        xy, covered = _stream_poses(run_dir / "global_pose.csv", stamps)
        how = "global_pose.csv (interpolated)"
        if not covered.all():
            how += f"; {int((~covered).sum())} scans outside its time span dropped"
        files, stamps, xy = [f for f, c in zip(files, covered) if c], stamps[covered], xy[covered]
    else:
        raise ClprError(
            f"{run_dir}: neither scan_poses.csv nor global_pose.csv; expected {EXPECTED}"
        )
    scans = [
        RawScan(f, int(t) // 1000, (float(p[0]), float(p[1]))) for f, t, p in zip(files, stamps, xy)
    ]
    return scans, how


def _layout(env: str) -> EnvironmentLayout:
    return EnvironmentLayout(
        env, "single_session", MULRAN_THRESHOLDS, (f"run_{TRAIN_RUN}",),
        tuple(f"run_{r}" for r in TEST_RUNS), CLOUD_FOLDER, LOCATIONS_CSV, CLOUD_FOLDER,
        LOCATIONS_CSV,
    )  # fmt: skip


@register("datasets", "mulran")
class MulRanDataset:
    def environments(self, req: PrepareRequest) -> list[str]:
        given = [e.lower() for e in req.envs or []]
        return chosen_environments(given, ENVIRONMENTS, "MulRan environment", "DCC, Riverside")

    def options(self, req: PrepareRequest) -> dict:
        return resolve_options("mulran", req.options, {"preprocess": ("clpr", "incloud")})

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        root = Path(req.root)
        recipe = (
            INCLOUD_PREPROCESS if req.options["preprocess"] == "incloud" else RAW_SCAN_PREPROCESS
        )
        if not root.is_dir():
            raise ClprError(f"{root}: dataset root not found; expected {EXPECTED}")
        out = {}
        for env in self.environments(req):
            env_dir = _env_dir(root, env)
            listed = {r: list_raw_run(_run_dir(env_dir, r)) for r in (TRAIN_RUN, *TEST_RUNS)}
            for run, (scans, how) in listed.items():
                if req.progress:
                    print(f"{env} run {run}: {len(scans)} scans, poses from {how}")
                convert_run(
                    scans,
                    scans_dir,
                    env,
                    f"run_{run}",
                    recipe,
                    0,
                    workers=req.workers,
                    progress=req.progress,
                )
            prepared = prepare_environment(scans_dir, _layout(env))
            out[env] = PreparedEnvironment(
                prepared.train, prepared.evaluation, scans_dir, root, dict(req.options)
            )
        return out
