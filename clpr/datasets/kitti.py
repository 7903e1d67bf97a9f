"""``clpr prepare kitti ROOT --seq 00 02 07 08``: KITTI odometry, converted (paper Table III).

Expected tree (the odometry download: velodyne laser data, calibration files, ground-truth
poses, unpacked into one ``dataset`` folder = ROOT)::

    ROOT/sequences/00/velodyne/000000.bin   float32 (x, y, z, reflectance) rows
    ROOT/sequences/00/times.txt             seconds, one line per scan
    ROOT/sequences/00/calib.txt             ``Tr:`` velodyne -> camera 0 (--position velodyne)
    ROOT/sequences/00/poses.txt             SemanticKITTI's refined poses (used when present)
    ROOT/poses/00.txt                       else the odometry 3x4 camera-0 poses

Each scan is preprocessed exactly as MulRan's (``clpr.data.preprocess``). The position of a scan
is, as LoGG3D-Net defines revisits, the camera position of SemanticKITTI's ``poses.txt``
(``--position velodyne``: the Velodyne origin ``pose @ Tr``); its horizontal coordinates are
(x, z) (the camera's y axis points down), stored as [northing, easting] = [z, x]. Environments
``kitti_<seq>``, evaluation only: single-session revisits, correct within 3 m inclusive (LoGG3D's
``<= 3``), database = scans at least 30 s older and the first one newer (``[:tt + 1]``), the
paper's sequences 00 02 07 08 by default (LoGG3D-Net's: ``--seq 00 02 05 06 07 08``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clpr.data.convert import (
    CLOUD_FOLDER,
    LOCATIONS_CSV,
    RawScan,
    convert_run,
    read_number_table,
)
from clpr.data.layout import KITTI_THRESHOLDS, EnvironmentLayout
from clpr.data.prepare import (
    PreparedEnvironment,
    PrepareRequest,
    prepare_environment,
    resolve_options,
)
from clpr.data.preprocess import RAW_SCAN_PREPROCESS
from clpr.errors import ClprError
from clpr.registry import register

DEFAULT_SEQUENCES = ("00", "02", "07", "08")  # the paper's Table III
EXPECTED = (
    "ROOT/sequences/<seq>/velodyne/*.bin, ROOT/sequences/<seq>/times.txt, ROOT/poses/<seq>.txt"
)


def read_calib_tr(path: Path) -> np.ndarray | None:
    """The 4x4 velodyne->camera transform from ``calib.txt`` (``Tr:`` line), None if absent."""
    if not path.is_file():
        return None
    for line_no, line in enumerate(path.read_text().splitlines(), start=1):
        if line.startswith("Tr:"):
            try:
                values = np.array([float(v) for v in line[3:].split()])
            except ValueError:
                raise ClprError(f"{path}: row {line_no}: non-numeric Tr") from None
            if values.shape != (12,) or not np.isfinite(values).all():
                raise ClprError(f"{path}: row {line_no}: Tr needs 12 finite numbers")
            return np.vstack([values.reshape(3, 4), [0, 0, 0, 1]])
    return None


def scan_positions(poses: np.ndarray, tr: np.ndarray | None) -> np.ndarray:
    """(N, 12) camera poses -> (N, 2) [z, x] of the Velodyne origin in the world frame."""
    n = len(poses)
    mats = np.concatenate([poses.reshape(n, 3, 4), np.tile([[[0, 0, 0, 1]]], (n, 1, 1))], axis=1)
    if tr is not None:
        mats = mats @ tr
    origin = mats[:, :3, 3]
    return np.stack([origin[:, 2], origin[:, 0]], axis=1)


POSITIONS = ("camera", "velodyne")


def pose_file(root: Path, seq: str) -> tuple[Path, str]:
    """SemanticKITTI's ``sequences/<seq>/poses.txt`` (the refined poses LoGG3D-Net uses) when
    present, else the odometry benchmark's ``poses/<seq>.txt``."""
    semantic = Path(root) / "sequences" / seq / "poses.txt"
    if semantic.is_file():
        return semantic, "SemanticKITTI sequences/<seq>/poses.txt"
    return Path(root) / "poses" / f"{seq}.txt", "odometry poses/<seq>.txt"


def positions_from(
    poses: np.ndarray, times_s: np.ndarray, seq_dir: Path, position: str, source: str
) -> tuple[np.ndarray, np.ndarray, str]:
    """([northing, easting] per scan, microsecond timestamps, how) from read pose rows and scan
    times (``experiments/kitti_revisits.py`` passes assumed times when a copy has none).

    ``camera``: the camera-0 position (LoGG3D-Net's revisit definition; its (x, z) here, its
    height y is not kept: positions are 2-D throughout clpr); ``velodyne``: the Velodyne origin
    ``pose @ Tr`` (calib.txt)."""
    tr = read_calib_tr(seq_dir / "calib.txt") if position == "velodyne" else None
    if position == "velodyne" and tr is None:
        raise ClprError(f"{seq_dir / 'calib.txt'}: no Tr line (needed for --position velodyne)")
    xy = scan_positions(poses, tr)
    stamps = np.round(np.asarray(times_s) * 1e6).astype(np.int64)
    how = f"{source}, {'Velodyne origin (pose @ Tr)' if tr is not None else 'camera position'}"
    return xy, stamps, how


def list_sequence(root: Path, seq: str, position: str = "camera") -> tuple[list[RawScan], str]:
    seq_dir = Path(root) / "sequences" / seq
    velodyne = seq_dir / "velodyne"
    if not velodyne.is_dir():
        raise ClprError(f"{velodyne}: not found; expected {EXPECTED}")
    files = sorted(velodyne.glob("*.bin"))
    if not files:
        raise ClprError(f"{velodyne}: no .bin scans")
    _, times = read_number_table(seq_dir / "times.txt", 1, "scan time (s)")
    path, source = pose_file(root, seq)
    _, poses = read_number_table(path, 12, "3x4 camera pose")
    for what, table, where in (("times", times, seq_dir / "times.txt"), ("poses", poses, path)):
        if len(table) != len(files):
            raise ClprError(
                f"{where}: {len(table)} {what} rows for {len(files)} scans in {velodyne}"
            )
    expected = [f"{i:06d}" for i in range(len(files))]
    odd = [f for f, e in zip(files, expected) if f.stem != e]
    if odd:
        raise ClprError(f"{odd[0]}: scans must be numbered 000000.. without gaps ({odd[0].stem})")
    xy, stamps, how = positions_from(poses, times[:, 0], seq_dir, position, source)
    scans = [RawScan(f, int(t), (float(p[0]), float(p[1]))) for f, t, p in zip(files, stamps, xy)]
    return scans, how


def _layout(env: str, seq: str) -> EnvironmentLayout:
    return EnvironmentLayout(
        env, "single_session", KITTI_THRESHOLDS, (), (f"seq_{seq}",), CLOUD_FOLDER,
        LOCATIONS_CSV, CLOUD_FOLDER, LOCATIONS_CSV,
    )  # fmt: skip


@register("datasets", "kitti")
class KittiDataset:
    def _sequences(self, req: PrepareRequest) -> list[str]:
        if req.envs:
            raise ClprError("dataset 'kitti' takes --seq (e.g. --seq 00 02), not --env")
        return [s.zfill(2) for s in (req.sequences or DEFAULT_SEQUENCES)]

    def environments(self, req: PrepareRequest) -> list[str]:
        return [f"kitti_{s}" for s in self._sequences(req)]

    def options(self, req: PrepareRequest) -> dict:
        return resolve_options("kitti", req.options, {"position": POSITIONS})

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        root = Path(req.root)
        if not (root / "sequences").is_dir():
            raise ClprError(f"{root}/sequences: not found; expected {EXPECTED}")
        out = {}
        for seq in self._sequences(req):
            env = f"kitti_{seq}"
            scans, how = list_sequence(root, seq, req.options.get("position", "camera"))
            if req.progress:
                print(f"{env}: {len(scans)} scans, positions from {how}")
            convert_run(
                scans,
                scans_dir,
                env,
                f"seq_{seq}",
                RAW_SCAN_PREPROCESS,
                0,
                workers=req.workers,
                progress=req.progress,
            )
            prepared = prepare_environment(scans_dir, _layout(env, seq))
            out[env] = PreparedEnvironment(
                None, prepared.evaluation, scans_dir, root, dict(req.options)
            )
        return out
