"""``clpr prepare scans ROOT --env NAME``: your own scans and trajectory, as one environment.

Expected tree (what a rosbag export and a SLAM system's trajectory give)::

    ROOT/environment.yaml                 optional: style, thresholds, matching (below)
    ROOT/<sequence>/scans/*.bin|.pcd|.npy one file per scan (as ``clpr index`` reads them)
    ROOT/<sequence>/trajectory.txt        TUM: ``timestamp tx ty tz qx qy qz qw`` (seconds)
      or ROOT/<sequence>/poses.txt        KITTI: a 3x4 row-major pose per scan, in file order
    ROOT/<sequence>/times.txt             optional: one time (s) per scan, in file-name order

A scan's time comes from ``times.txt`` or else from its file name (seconds with a fraction,
``1565000000.123456.bin``, or an integer in ns, us, ms or s). A TUM trajectory is matched by
time: each scan takes the pose nearest in time, and a scan with none within ``tolerance_s``
is refused naming the file (``drop_unmatched: true`` drops such scans instead, saying how many).
KITTI poses pair with the scans by order. Positions are the trajectory's horizontal
coordinates: (x, y) when z is up (``up: z``, LiDAR SLAM's frame; stored as [northing, easting] =
[y, x]), (x, z) when y is up (``up: y``, KITTI's camera frame; [z, x] as ``clpr prepare kitti``).

One sequence gives a single-session environment (trained on its scans and evaluated on its
revisits); several sequences of one area a multi-session one (every sequence against every
other). ``environment.yaml`` overrides any of: ``style``, ``train_positive_m``,
``train_negative_m``, ``test_m``, ``time_window_s``, ``train`` / ``test`` (the sequences each
uses, default all), ``trajectory`` (``tum`` or ``kitti``, default: the file present),
``tolerance_s`` (0.05), ``up``, ``drop_unmatched``. Every scan is preprocessed as every other
dataset's raw scans (``clpr.data.preprocess``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from clpr.data.convert import CLOUD_FOLDER, LOCATIONS_CSV, RawScan, convert_run, read_number_table
from clpr.data.layout import EnvironmentLayout, Thresholds
from clpr.data.prepare import PreparedEnvironment, PrepareRequest, prepare_environment
from clpr.data.preprocess import RAW_SCAN_PREPROCESS
from clpr.errors import ClprError
from clpr.place.scans import SUFFIXES, raw_points
from clpr.registry import register

SETTINGS_FILE = "environment.yaml"
EXPECTED = ("ROOT/<sequence>/scans/*.bin|.pcd|.npy with ROOT/<sequence>/trajectory.txt (TUM) "
            "or ROOT/<sequence>/poses.txt (KITTI)")  # fmt: skip
# defaults per style: MulRan's (a sequence's own revisits) and Oxford's (runs of one route)
STYLE_DEFAULTS = {
    "single_session": {"train_positive_m": 10.0, "train_negative_m": 20.0, "test_m": 10.0,
                       "time_window_s": 90.0},
    "multi_session": {"train_positive_m": 10.0, "train_negative_m": 50.0, "test_m": 25.0,
                      "time_window_s": None},
}  # fmt: skip


class Settings(BaseModel):
    model_config = ConfigDict(extra="forbid")
    style: Optional[Literal["single_session", "multi_session"]] = None
    train_positive_m: Optional[float] = None
    train_negative_m: Optional[float] = None
    test_m: Optional[float] = None
    time_window_s: Optional[float] = None
    train: Optional[list[str]] = None
    test: Optional[list[str]] = None
    trajectory: Optional[Literal["tum", "kitti"]] = None
    tolerance_s: float = 0.05
    up: Optional[Literal["z", "y"]] = None
    drop_unmatched: bool = False


def read_settings(root: Path) -> Settings:
    path = root / SETTINGS_FILE
    if not path.is_file():
        return Settings()
    try:
        data = yaml.safe_load(path.read_text()) or {}
        return Settings.model_validate(data)
    except yaml.YAMLError as exc:
        raise ClprError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or "(top level)"
        raise ClprError(f"{path}: key '{where}': {err['msg']}") from None


def sequences_of(root: Path) -> list[str]:
    if not root.is_dir():
        raise ClprError(f"{root}: not found; expected {EXPECTED}")
    found = sorted(p.name for p in root.iterdir() if (p / "scans").is_dir())
    if not found:
        raise ClprError(f"{root}: no <sequence>/scans folder; expected {EXPECTED}")
    return found


def resolved(settings: Settings, sequences: list[str]) -> dict:
    """Every setting with its default filled in (what the prepared index records)."""
    style = settings.style or ("single_session" if len(sequences) == 1 else "multi_session")
    out = {**STYLE_DEFAULTS[style], "style": style}
    for key in ("train_positive_m", "train_negative_m", "test_m", "time_window_s"):
        if getattr(settings, key) is not None:
            out[key] = getattr(settings, key)
    for key in ("train", "test"):
        chosen = getattr(settings, key) or sequences
        unknown = [s for s in chosen if s not in sequences]
        if unknown:
            raise ClprError(f"{SETTINGS_FILE}: {key}: no sequence '{unknown[0]}' "
                            f"(found: {', '.join(sequences)})")  # fmt: skip
        out[key] = list(chosen)
    keep = ("trajectory", "tolerance_s", "up", "drop_unmatched")
    return {**out, **{k: getattr(settings, k) for k in keep}}


# -- one sequence: scans, their times, their positions ----------------------------------------
def scan_files(folder: Path) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in SUFFIXES)
    if not files:
        raise ClprError(f"{folder}: no scans ({', '.join(SUFFIXES)})")
    return files


def time_from_name(path: Path) -> float:
    """Seconds from a scan's file name: ``<s>.<fraction>`` or an integer in ns, us, ms or s."""
    stem = path.stem
    try:
        if "." in stem:
            return float(stem)
        value = int(stem)
    except ValueError:
        raise ClprError(f"{path}: no time in its name; name scans by timestamp or give "
                        f"times.txt in {path.parent.parent}") from None  # fmt: skip
    for scale in (1e18, 1e15, 1e12, 1e9):  # the first unit that gives a plausible epoch
        if value >= scale:
            return value / (scale / 1e9)
    raise ClprError(f"{path}: '{stem}' looks like an index, not a time; give times.txt in "
                    f"{path.parent.parent} (one time in seconds per scan)")  # fmt: skip


def scan_times(seq_dir: Path, files: list[Path]) -> np.ndarray:
    times_file = seq_dir / "times.txt"
    if times_file.is_file():
        _, times = read_number_table(times_file, 1, "scan time (s)")
        if len(times) != len(files):
            raise ClprError(f"{times_file}: {len(times)} times for {len(files)} scans")
        return times[:, 0]
    return np.array([time_from_name(f) for f in files])


def read_tum(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(times (s), positions (N, 3)) of a TUM trajectory, in increasing time."""
    _, rows = read_number_table(path, 8, "TUM pose (timestamp tx ty tz qx qy qz qw)")
    if not np.isfinite(rows).all():
        bad = int(np.flatnonzero(~np.isfinite(rows).all(axis=1))[0])
        raise ClprError(f"{path}: pose {bad + 1}: not a finite number")
    if len(rows) > 1 and not (np.diff(rows[:, 0]) > 0).all():
        bad = int(np.flatnonzero(np.diff(rows[:, 0]) <= 0)[0]) + 2
        raise ClprError(f"{path}: pose {bad}: timestamps must increase")
    return rows[:, 0], rows[:, 1:4]


def match_in_time(files, times, pose_times, positions, settings: dict, where: Path):
    """Each scan's position: the pose nearest in time within the tolerance."""
    nearest = np.zeros(len(times), int)
    if len(pose_times) > 1:
        right = np.clip(np.searchsorted(pose_times, times), 1, len(pose_times) - 1)
        left = right - 1
        closer = np.abs(pose_times[left] - times) <= np.abs(pose_times[right] - times)
        nearest = np.where(closer, left, right)
    gap = np.abs(pose_times[nearest] - times)
    unmatched = np.flatnonzero(gap > settings["tolerance_s"])
    if len(unmatched) and not settings["drop_unmatched"]:
        k = int(unmatched[0])
        raise ClprError(
            f"{files[k]}: no pose within {settings['tolerance_s']} s in {where} (nearest "
            f"{gap[k]:.3f} s away; {len(unmatched)} such scans; drop_unmatched: true in "
            f"{SETTINGS_FILE} drops them)"
        )
    keep = gap <= settings["tolerance_s"]
    return keep, positions[nearest]


def horizontal(xyz: np.ndarray, up: str) -> np.ndarray:
    """[northing, easting] of 3-D positions: [y, x] with z up, [z, x] with y up."""
    return np.stack([xyz[:, 1], xyz[:, 0]] if up == "z" else [xyz[:, 2], xyz[:, 0]], axis=1)


def list_sequence(seq_dir: Path, settings: dict) -> tuple[list[RawScan], str]:
    files = scan_files(seq_dir / "scans")
    times = scan_times(seq_dir, files)
    kind = settings["trajectory"] or ("tum" if (seq_dir / "trajectory.txt").is_file() else "kitti")
    if kind == "tum":
        pose_times, xyz = read_tum(seq_dir / "trajectory.txt")
        keep, xyz = match_in_time(files, times, pose_times, xyz, settings,
                                  seq_dir / "trajectory.txt")  # fmt: skip
        up, how = settings["up"] or "z", "TUM trajectory.txt, nearest pose in time"
    else:
        _, poses = read_number_table(seq_dir / "poses.txt", 12, "3x4 pose (KITTI)")
        if len(poses) != len(files):
            raise ClprError(f"{seq_dir / 'poses.txt'}: {len(poses)} poses for {len(files)} "
                            f"scans in {seq_dir / 'scans'}")  # fmt: skip
        keep, xyz = np.ones(len(files), bool), poses[:, [3, 7, 11]]
        up, how = settings["up"] or "y", "KITTI poses.txt, one per scan in order"
    xy = horizontal(xyz, up)
    stamps = np.round(times * 1e6).astype(np.int64)
    scans = [RawScan(f, int(t), (float(p[0]), float(p[1])))
             for f, t, p, k in zip(files, stamps, xy, keep) if k]  # fmt: skip
    if not keep.all():
        how += f"; {int((~keep).sum())} scans without a pose dropped"
    return scans, how


@register("datasets", "scans")
class ScanFolderDataset:
    def environments(self, req: PrepareRequest) -> list[str]:
        if req.sequences:
            raise ClprError("dataset 'scans' takes --env NAME (one environment), not --seq")
        names = req.envs or [Path(req.root).resolve().name.lower()]
        if len(names) != 1:
            raise ClprError("dataset 'scans': one environment per ROOT (--env NAME)")
        return names

    def options(self, req: PrepareRequest) -> dict:
        if req.options:
            raise ClprError(f"dataset 'scans' takes no --{next(iter(req.options))} (its "
                            f"settings are in ROOT/{SETTINGS_FILE})")  # fmt: skip
        root = Path(req.root)
        return resolved(read_settings(root), sequences_of(root))

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        root, settings = Path(req.root), req.options
        env = self.environments(req)[0]
        for seq in sorted(set(settings["train"]) | set(settings["test"])):
            scans, how = list_sequence(root / seq, settings)
            if req.progress:
                print(f"{env} sequence {seq}: {len(scans)} scans, positions from {how}")
            convert_run(scans, scans_dir, env, seq, RAW_SCAN_PREPROCESS, 0,
                        workers=req.workers, progress=req.progress, reader=raw_points)  # fmt: skip
        prepared = prepare_environment(scans_dir, _layout(env, settings))
        return {env: PreparedEnvironment(prepared.train, prepared.evaluation, scans_dir, root,
                                         dict(settings))}  # fmt: skip


def _layout(env: str, settings: dict) -> EnvironmentLayout:
    window = settings["time_window_s"] if settings["style"] == "single_session" else None
    th = Thresholds(
        settings["train_positive_m"], settings["train_negative_m"], settings["test_m"], window
    )
    return EnvironmentLayout(
        env, settings["style"], th, tuple(settings["train"]), tuple(settings["test"]),
        CLOUD_FOLDER, LOCATIONS_CSV, CLOUD_FOLDER, LOCATIONS_CSV,
    )  # fmt: skip
