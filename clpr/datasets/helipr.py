"""``clpr prepare helipr ROOT --sensors Ouster Velodyne Aeva Avia``: HeLiPR, one environment per
sensor (``helipr_<sensor>``), converted.

Expected tree (HeLiPR-Place-Recognition's: its validation download unpacked into
``data_validation/`` and ``data_overlap/``; HeLiPR-Pointcloud-Toolbox writes other sequences in
the same layout)::

    ROOT/data_validation/Town01-Ouster/LiDAR/<timestamp_ns>.bin   float32 (x, y, z, intensity)
    ROOT/data_validation/Town01-Ouster/trajectory.csv             header naming timestamp, x, y
    ROOT/data_validation/Town01-Avia/...  Town02-Aeva/...  Roundabout01-Velodyne/...
    ROOT/data_overlap/overlap_matrix_validation_Town.txt          (clpr.data.overlap)

Livox is HeLiPR's Avia (``--sensors livox`` is accepted). Per sensor: training tuples from every
sequence of ``--train-location`` (default Roundabout; positives within 10 m, negatives beyond
20 m, MulRan's, the same group's roads), evaluation on the sequences of ``--test-location``
(default Town): clpr's multi-session evaluation (every sequence against every other, correct
within 10 m) and HeLiPR's cross-sensor Recall@1/@5 on the overlap ground truth
(``clpr.eval.benchmarks``; database: a sensor's sequence 01, queries: every sequence of another
sensor). A scan's position is its trajectory row's (x, y), stored as [northing, easting] =
[y, x]. Scans are preprocessed as MulRan's (range 0.1-80 m, RANSAC ground, 25 m crop,
``--crop-radius`` etc. change it). Bridge's grouped matrices (Bridge01-04, Bridge02-03) are not
read: use Roundabout or Town as the test location.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clpr.data.convert import (
    CLOUD_FOLDER,
    LOCATIONS_CSV,
    RawScan,
    convert_run,
    files_of_rows,
    read_float32_xyzi,
)
from clpr.data.geometry import geometry_options, preprocess_of
from clpr.data.layout import EnvironmentLayout, Thresholds
from clpr.data.overlap import OVERLAP_FILE, OverlapTruth, read_overlap_rows, save_overlap
from clpr.data.prepare import (
    PreparedEnvironment,
    PrepareRequest,
    Text,
    chosen_environments,
    prepare_environment,
    resolve_options,
)
from clpr.data.preprocess import RAW_SCAN_PREPROCESS
from clpr.data.records import Neighbours
from clpr.errors import ClprError
from clpr.registry import register

SENSORS = {"ouster": "Ouster", "velodyne": "Velodyne", "aeva": "Aeva", "avia": "Avia"}
ALIASES = {"livox": "avia"}
THRESHOLDS = Thresholds(10.0, 20.0, 10.0)
EXPECTED = (
    "ROOT/data_validation/<Location><NN>-<Sensor>/LiDAR/*.bin with trajectory.csv, "
    "ROOT/data_overlap/overlap_matrix_validation_<Location>.txt"
)


@dataclass(frozen=True)
class Sequence:
    """One ``<Location><NN>-<Sensor>`` folder: its scans in trajectory order."""

    name: str
    files: list[Path]
    stamps_ns: np.ndarray
    xy: np.ndarray


def sequences_root(root: Path) -> Path:
    inner = root / "data_validation"
    return inner if inner.is_dir() else root


def location_folders(seq_root: Path, location: str) -> list[Path]:
    """Every sensor's and sequence's folder of a location, in sorted name order (the matrix's)."""
    pattern = re.compile(rf"{re.escape(location)}\d+-[A-Za-z]+")
    found = sorted(
        (p for p in seq_root.iterdir() if p.is_dir() and pattern.fullmatch(p.name)),
        key=lambda p: p.name,
    )
    if not found:
        raise ClprError(f"{seq_root}: no {location}<NN>-<Sensor> folder; expected {EXPECTED}")
    return found


def read_trajectory(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(timestamps ns, (N, 2) x y) of a ``trajectory.csv``."""
    if not path.is_file():
        raise ClprError(f"{path}: trajectory not found; expected {EXPECTED}")
    with path.open(newline="") as handle:
        rows = [r for r in csv.reader(handle) if r]
    header = [h.strip() for h in rows[0]] if rows else []
    if not {"timestamp", "x", "y"} <= set(header):
        raise ClprError(f"{path}: header must name timestamp, x and y, got '{','.join(header)}'")
    col_t, col_x, col_y = header.index("timestamp"), header.index("x"), header.index("y")
    stamps, xy = [], []
    for line_no, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ClprError(f"{path}: row {line_no}: {len(row)} values, header has {len(header)}")
        try:
            stamps.append(int(row[col_t]))
            xy.append((float(row[col_x]), float(row[col_y])))
        except ValueError:
            raise ClprError(f"{path}: row {line_no}: non-numeric value") from None
        if not np.isfinite(xy[-1]).all():
            raise ClprError(f"{path}: row {line_no}: non-finite value")
    if not stamps:
        raise ClprError(f"{path}: no trajectory rows")
    return np.array(stamps, np.int64), np.array(xy, np.float64)


def read_sequence(folder: Path) -> Sequence:
    stamps, xy = read_trajectory(folder / "trajectory.csv")
    lidar = folder / "LiDAR"
    if not lidar.is_dir():
        raise ClprError(f"{lidar}: scan folder not found; expected {EXPECTED}")
    names = [str(t) for t in stamps]
    files = files_of_rows(folder / "trajectory.csv", names, lidar, "timestamp", "rows", "scan")
    return Sequence(folder.name, files, stamps, xy)


# A LiDAR scan in metres reaches well beyond this; a cloud inside it is a normalised copy, which
# the metric preprocessing (range, ground, crop) would silently mangle.
METRIC_REACH_M = 2.0


def read_metric_scan(path: Path) -> np.ndarray:
    """A scan's float32 (x, y, z, intensity) rows, refused when it is not in metres."""
    points = read_float32_xyzi(path)
    xyz = points[:, :3][np.isfinite(points[:, :3]).all(axis=1)]
    if len(xyz) and float(np.abs(xyz).max()) <= METRIC_REACH_M:
        raise ClprError(
            f"{path}: every point within {METRIC_REACH_M:g} m of the sensor: not a "
            "metric scan (a normalised copy?); clpr prepare helipr reads metres"
        )
    return points


def _sensor_of(folder_name: str) -> str:
    return folder_name.rsplit("-", 1)[1].lower()


def _raw_scans(seq: Sequence) -> list[RawScan]:
    return [
        RawScan(f, int(t) // 1000, (float(y), float(x)))
        for f, t, (x, y) in zip(seq.files, seq.stamps_ns, seq.xy)
    ]


def _overlap_truths(root: Path, location: str, tests: dict[str, list[Sequence]]) -> dict:
    """Per sensor: its test scans' matrix indices and overlap positives, from one pass over the
    location's matrix."""
    folders = location_folders(sequences_root(root), location)
    read = {q.name: len(q.files) for seqs in tests.values() for q in seqs}
    offsets, start = {}, 0
    for folder in folders:  # every folder counts, prepared or not: the matrix indexes them all
        offsets[folder.name] = start
        count = read.get(folder.name)
        start += count if count is not None else len(read_trajectory(folder / "trajectory.csv")[0])
    index = {
        s: [offsets[q.name] + np.arange(len(q.files)) for q in seqs] for s, seqs in tests.items()
    }
    wanted = np.concatenate([i for rows in index.values() for i in rows])
    path = root / "data_overlap" / f"overlap_matrix_validation_{location}.txt"
    rows = read_overlap_rows(path, start, wanted)
    return {
        sensor: OverlapTruth(
            location,
            [q.name for q in seqs],
            [q.stamps_ns // 1000 for q in seqs],
            index[sensor],
            Neighbours.from_lists([rows[int(i)] for i in np.concatenate(index[sensor])]),
        )
        for sensor, seqs in tests.items()
    }


def _layout(env: str, train: list[Sequence], test: list[Sequence]) -> EnvironmentLayout:
    return EnvironmentLayout(
        env,
        "multi_session",
        THRESHOLDS,
        tuple(s.name for s in train),
        tuple(s.name for s in test),
        CLOUD_FOLDER,
        LOCATIONS_CSV,
        CLOUD_FOLDER,
        LOCATIONS_CSV,
    )


@register("datasets", "helipr")
class HeLiPRDataset:
    def environments(self, req: PrepareRequest) -> list[str]:
        given = [ALIASES.get(e.lower(), e.lower()) for e in (req.envs or [])]
        valid = "Ouster, Velodyne, Aeva, Avia (Livox)"
        return [f"helipr_{s}" for s in chosen_environments(given, SENSORS, "HeLiPR sensor", valid)]

    def options(self, req: PrepareRequest) -> dict:
        valid = {
            "train_location": Text("Roundabout"),
            "test_location": Text("Town"),
            **geometry_options(RAW_SCAN_PREPROCESS),
        }
        return resolve_options("helipr", req.options, valid)

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        root = Path(req.root)
        if not root.is_dir():
            raise ClprError(f"{root}: dataset root not found; expected {EXPECTED}")
        opts, seq_root = req.options, sequences_root(Path(req.root))
        recipe = preprocess_of(opts, RAW_SCAN_PREPROCESS, "helipr")
        if opts["train_location"] == opts["test_location"]:
            raise ClprError(
                f"dataset 'helipr': --train-location and --test-location are both "
                f"{opts['test_location']}; a location trains or tests, not both"
            )
        sensors = [env.removeprefix("helipr_") for env in self.environments(req)]
        split = {}
        for role in ("train", "test"):
            folders = location_folders(seq_root, opts[f"{role}_location"])
            split[role] = {
                s: [read_sequence(f) for f in folders if _sensor_of(f.name) == s] for s in sensors
            }
        for sensor in sensors:
            for role in ("train", "test"):
                if not split[role][sensor]:
                    raise ClprError(
                        f"{seq_root}: no {opts[role + '_location']}<NN>-"
                        f"{SENSORS[sensor]} folder ({role}); expected {EXPECTED}"
                    )
        truths = _overlap_truths(root, opts["test_location"], split["test"])
        out = {}
        for sensor in sensors:
            env = f"helipr_{sensor}"
            for seq in split["train"][sensor] + split["test"][sensor]:
                if req.progress:
                    print(f"{env} {seq.name}: {len(seq.files)} scans")
                convert_run(
                    _raw_scans(seq),
                    scans_dir,
                    env,
                    seq.name,
                    recipe,
                    0,
                    workers=req.workers,
                    progress=req.progress,
                    reader=read_metric_scan,
                )
            save_overlap(scans_dir / env / OVERLAP_FILE, truths[sensor])
            prepared = prepare_environment(
                scans_dir, _layout(env, split["train"][sensor], split["test"][sensor])
            )
            benchmark = {
                "name": "helipr",
                "sensor": SENSORS[sensor],
                "location": opts["test_location"],
                "overlap": f"{env}/{OVERLAP_FILE}",
            }
            out[env] = PreparedEnvironment(
                prepared.train, prepared.evaluation, scans_dir, root, dict(opts), benchmark
            )
        return out
