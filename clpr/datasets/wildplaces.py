"""``clpr prepare wildplaces ROOT [--env Venman --env Karawatha]``: Wild-Places (v3.0), converted.

Expected tree (the CSIRO Data Access Portal download; each sequence folder directly under ROOT,
or under a ``Venman`` / ``Karawatha`` folder)::

    ROOT/V-01/Clouds_downsampled/<time>.bin   float32 (x, y, z, intensity) rows, one submap
    ROOT/V-01/submap_poses.csv                header ``%time,x,y,z,qx,qy,qz,qw``; one row per
                                              submap, ``<time>`` its file name (seconds)
    ROOT/V-02 ... V-04, K-01 ... K-04

The facts come from csiro-robotics/Wild-Places (``training/*/make_*``, ``eval/``):
* training: sequences 01 and 02 of each forest, submaps outside the forest's three test regions
  and outside the twelve 30 m buffer circles around them; positives within 3 m, negatives
  beyond 20 m;
* inter-sequence evaluation: every sequence of the forest against every other, the database
  all of its submaps, the queries those inside the test regions, correct within 3 m
  (``eval/generate_splits/testing_sets.py``): clpr's multi-session evaluation of the
  environment, with Wild-Places' MRR beside it (``clpr.eval.benchmarks``);
* intra-sequence evaluation on sequences 03 and 04: revisits 3 m / 600 s, Recall@1 and max F1
  (``eval/scancontext/sc_eval_config.yaml``; ``eval/intra-sequence.py`` defaults to 5 m /
  300 s, which the published table does not use).
Positions: [northing, easting] = the pose's (y, x), as the scripts' ``northing = y``. Points
inside a polygon by ``matplotlib.path`` (already a dependency) instead of shapely; the buffer
circles are exact circles (shapely's are 64-gons inside them: a few centimetres apart).

Submaps are aggregated forest clouds: by default the ground is kept (the forest floor is not a
plane, and Wild-Places' own loaders keep it) and the crop is 30 m (``--crop-radius``,
``--max-range``, ``--ground``, ``--voxel`` change them). Earlier releases (v1/v2: ``.pcd``
clouds, ``poses_aligned.csv``) are refused with a line saying so.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.path import Path as Polygon

from clpr.data.convert import CLOUD_FOLDER, LOCATIONS_CSV, RawScan, convert_run, files_of_rows
from clpr.data.geometry import geometry_options, preprocess_of
from clpr.data.layout import EnvironmentLayout, Thresholds
from clpr.data.prepare import (
    PreparedEnvironment,
    PrepareRequest,
    chosen_environments,
    prepare_environment,
    resolve_options,
)
from clpr.data.preprocess import PreprocessConfig
from clpr.errors import ClprError
from clpr.registry import register

CLOUDS, POSES = "Clouds_downsampled", "submap_poses.csv"
SEQUENCES, TRAIN_SEQUENCES, INTRA_SEQUENCES = ("01", "02", "03", "04"), ("01", "02"), ("03", "04")
# Wild-Places' thresholds: positives 3 m, negatives 20 m, a correct retrieval within 3 m.
THRESHOLDS = Thresholds(3.0, 20.0, 3.0)
INTRA_WORLD_M, INTRA_TIME_S = 3.0, 600.0
BUFFER_M = 30.0
PREPROCESS = PreprocessConfig(min_range_m=0.1, max_range_m=80.0, ground="none", crop_radius_m=30.0)
EXPECTED = f"ROOT/<V-01..K-04>/{CLOUDS}/*.bin with ROOT/<V-01..K-04>/{POSES}"


@dataclass(frozen=True)
class Forest:
    name: str
    prefix: str  # sequence folders <prefix>-01 ...
    tests: tuple  # test-region polygons, (x, y) vertices
    buffers: tuple  # buffer circle centres (x, y)

    def split(self, xy: np.ndarray) -> np.ndarray:
        """'test', 'buffer' or 'train' per (x, y), in Wild-Places' order (test first)."""
        inside = np.zeros(len(xy), bool)
        for vertices in self.tests:
            inside |= Polygon(np.asarray(vertices, float)).contains_points(xy)
        near = np.zeros(len(xy), bool)
        for centre in self.buffers:
            near |= np.linalg.norm(xy - np.asarray(centre, float), axis=1) < BUFFER_M
        return np.where(inside, "test", np.where(near, "buffer", "train"))


# Test regions and buffer centres of csiro-robotics/Wild-Places' split scripts (P1-P6, B1-B12).
FORESTS = {
    "venman": Forest(
        "Venman",
        "V",
        (
            ((-468, -82), (-468, 44), (-314, 44), (-305, 12), (-192, 44), (-192, -82)),
            ((-78, -171), (-78, -215), (-305, -215), (-305, -171)),
            ((-62, 70), (95, 70), (142, 0), (140, -142), (-62, -142)),
        ),
        ((-63, 40), (114, -143), (-77, -205), (-310, -171), (-433, -82), (-189, 12)),
    ),
    "karawatha": Forest(
        "Karawatha",
        "K",
        (
            ((-150, 8), (300, 8), (300, -210), (-150, -210)),
            ((-215, 618), (-74, 618), (-74, 423), (-215, 423)),
            ((-513, 300), (-513, 37), (-321, 37), (-321, 300)),
        ),
        ((-216, 606), (-98, 428), (-316, 260), (-321, 63), (-149, -22), (300, -134)),
    ),
}


def sequence_dir(root: Path, forest: Forest, seq: str) -> Path:
    name = f"{forest.prefix}-{seq}"
    for folder in (root / name, root / forest.name / name):
        if folder.is_dir():
            return folder
    raise ClprError(f"{root / name}: sequence folder not found; expected {EXPECTED}")


@dataclass(frozen=True)
class Submaps:
    files: list[Path]
    times: list[str]  # the file names' seconds, as written
    xy: np.ndarray  # (N, 2) the poses' x, y


def read_sequence(folder: Path) -> Submaps:
    """A sequence's submaps in pose-file order, each matched to its cloud file."""
    clouds, poses = folder / CLOUDS, folder / POSES
    if not poses.is_file():
        older = folder / "poses_aligned.csv"
        hint = " (poses_aligned.csv: a v1/v2 release; clpr reads v3.0)" if older.is_file() else ""
        raise ClprError(f"{poses}: pose file not found{hint}; expected {EXPECTED}")
    if not clouds.is_dir():
        raise ClprError(f"{clouds}: cloud folder not found; expected {EXPECTED}")
    times, xy = _read_poses(poses)
    if any(clouds.glob("*.pcd")) and not any(clouds.glob("*.bin")):
        raise ClprError(f"{clouds}: .pcd clouds (a v1/v2 release); clpr reads v3.0's .bin")
    files = files_of_rows(poses, times, clouds, "time", "pose rows", "cloud")
    return Submaps(files, times, xy)


def _read_poses(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    if not rows:
        raise ClprError(f"{path}: empty pose file")
    header = [h.strip() for h in rows[0]]
    time_key = next((k for k in ("%time", "timestamp") if k in header), None)
    if time_key is None or "x" not in header or "y" not in header:
        raise ClprError(f"{path}: header must name %time, x and y, got '{','.join(header)}'")
    col_t, col_x, col_y = header.index(time_key), header.index("x"), header.index("y")
    times, xy = [], []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise ClprError(f"{path}: row {line_no}: {len(row)} values, header has {len(header)}")
        try:
            t, x, y = float(row[col_t]), float(row[col_x]), float(row[col_y])
        except ValueError:
            raise ClprError(f"{path}: row {line_no}: non-numeric value") from None
        if not np.isfinite([t, x, y]).all():
            raise ClprError(f"{path}: row {line_no}: non-finite value")
        times.append(row[col_t].strip())
        xy.append((x, y))
    if not times:
        raise ClprError(f"{path}: no pose rows")
    return times, np.array(xy, dtype=np.float64)


def _raw_scans(submaps: Submaps) -> list[RawScan]:
    stamps = [round(float(t) * 1e6) for t in submaps.times]
    return [
        RawScan(f, int(us), (float(y), float(x)))
        for f, us, (x, y) in zip(submaps.files, stamps, submaps.xy)
    ]


def _layout(env: str, forest: Forest) -> EnvironmentLayout:
    runs = tuple(f"{forest.prefix}-{s}" for s in SEQUENCES)
    train = tuple(f"{forest.prefix}-{s}" for s in TRAIN_SEQUENCES)
    return EnvironmentLayout(
        env,
        "multi_session",
        THRESHOLDS,
        train,
        runs,
        CLOUD_FOLDER,
        LOCATIONS_CSV,
        CLOUD_FOLDER,
        LOCATIONS_CSV,
    )


def _xy(positions: np.ndarray) -> np.ndarray:
    return positions[:, ::-1]  # [northing, easting] = [y, x] back to (x, y)


@register("datasets", "wildplaces")
class WildPlacesDataset:
    def environments(self, req: PrepareRequest) -> list[str]:
        given = [e.lower() for e in req.envs or []]
        return chosen_environments(given, FORESTS, "Wild-Places forest", "Venman, Karawatha")

    def options(self, req: PrepareRequest) -> dict:
        return resolve_options("wildplaces", req.options, geometry_options(PREPROCESS))

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        root = Path(req.root)
        if not root.is_dir():
            raise ClprError(f"{root}: dataset root not found; expected {EXPECTED}")
        recipe = preprocess_of(req.options, PREPROCESS, "wildplaces")
        envs = self.environments(req)
        listed = {
            env: {s: read_sequence(sequence_dir(root, FORESTS[env], s)) for s in SEQUENCES}
            for env in envs
        }  # every pose file checked before any cloud is converted
        out = {}
        for env in envs:
            forest = FORESTS[env]
            for seq, submaps in listed[env].items():
                if req.progress:
                    print(f"{forest.name} {forest.prefix}-{seq}: {len(submaps.files)} submaps")
                convert_run(
                    _raw_scans(submaps),
                    scans_dir,
                    env,
                    f"{forest.prefix}-{seq}",
                    recipe,
                    0,
                    workers=req.workers,
                    progress=req.progress,
                )
            prepared = prepare_environment(
                scans_dir,
                _layout(env, forest),
                train_keep=lambda pos, f=forest: f.split(_xy(pos)) == "train",
                query_keep=lambda pos, f=forest: f.split(_xy(pos)) == "test",
            )
            benchmark = {
                "name": "wildplaces",
                "intra_runs": [f"{forest.prefix}-{s}" for s in INTRA_SEQUENCES],
                "intra_world_m": INTRA_WORLD_M,
                "intra_time_s": INTRA_TIME_S,
            }
            out[env] = PreparedEnvironment(
                prepared.train, prepared.evaluation, scans_dir, root, dict(req.options), benchmark
            )
        return out
