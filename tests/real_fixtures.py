"""Writers of small fixtures in the real datasets' on-disk formats, with hand-placed poses.

Raw scans are a ground plane 1.7 m below the sensor plus a few boxes whose place depends on the
scan's position (so scans of one place look alike); a few thousand points each.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from conftest import write_run


def raw_scan(position, seed: int, n_ground: int = 1500) -> np.ndarray:
    """(N, 4) float32 x, y, z, intensity in the sensor frame."""
    rng = np.random.default_rng(seed)
    ground = np.column_stack(
        [rng.uniform(-20, 20, n_ground), rng.uniform(-20, 20, n_ground), np.full(n_ground, -1.7)]
    )
    place = np.random.default_rng(int(abs(position[0]) // 5 * 1000 + abs(position[1]) // 5))
    boxes = []
    for _ in range(4):
        centre = place.uniform(-15, 15, 2)
        size = place.uniform(1, 4, 3)
        pts = rng.uniform(-0.5, 0.5, (300, 3)) * size
        pts[:, :2] += centre
        pts[:, 2] += size[2] / 2 - 1.7
        boxes.append(pts)
    xyz = np.concatenate([ground, *boxes])
    xyz += rng.normal(0, 0.01, xyz.shape)
    return np.column_stack([xyz, rng.uniform(0, 1, len(xyz))]).astype("<f4")


def pose_row(x: float, y: float) -> list[float]:
    """A 3x4 pose (identity rotation), row-major."""
    return [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, 0]


# -- MulRan ------------------------------------------------------------------------------------
MULRAN_TRAIN = [(0, 0), (3, 0), (6, 0), (40, 0), (43, 0), (46, 0), (80, 0), (83, 0)]
# Runs 02/03: out along x and back; the scan at 150 s is 1 m from the one at 0 s (a revisit).
MULRAN_TEST = [(0, 0), (30, 0), (60, 0), (90, 0), (60, 1), (31, 1), (1, 0)]
T0_NS = 1_567_000_000_000_000_000


def write_mulran_run(env_dir: Path, run: str, positions, poses: str = "scan", seed: int = 0):
    """``<env_dir>/<run>/Ouster/<ns>.bin`` + scan_poses.csv (or global_pose.csv); scans 25 s
    apart. Returns the nanosecond timestamps."""
    ouster = env_dir / run / "Ouster"
    ouster.mkdir(parents=True, exist_ok=True)
    stamps = [T0_NS + k * 25_000_000_000 for k in range(len(positions))]
    for k, (t, p) in enumerate(zip(stamps, positions)):
        raw_scan(p, seed * 100 + k).tofile(ouster / f"{t}.bin")
    if poses == "scan":
        lines = [",".join([str(t), *map(str, pose_row(*p))]) for t, p in zip(stamps, positions)]
        (env_dir / run / "scan_poses.csv").write_text("\n".join(lines) + "\n")
    else:  # a denser pose stream, half-way between scans too, starting before the first scan
        rows = []
        for k in range(len(positions) - 1):
            (x0, y0), (x1, y1) = positions[k], positions[k + 1]
            for f in (0.0, 0.5):
                t = stamps[k] + int(f * 25_000_000_000)
                rows.append([t, *pose_row(x0 + f * (x1 - x0), y0 + f * (y1 - y0))])
        rows.append([stamps[-1], *pose_row(*positions[-1])])
        rows.insert(0, [stamps[0] - 1_000_000_000, *pose_row(*positions[0])])
        text = "\n".join(",".join(str(v) for v in r) for r in rows)
        (env_dir / run / "global_pose.csv").write_text(text + "\n")
    return stamps


def write_mulran(root: Path, env_folder: str = "DCC", global_pose_run: str | None = None) -> Path:
    env_dir = root / env_folder
    write_mulran_run(env_dir, f"{env_folder}01", MULRAN_TRAIN, seed=1)
    for k, run in enumerate(("02", "03")):
        poses = "global" if run == global_pose_run else "scan"
        write_mulran_run(env_dir, f"{env_folder}{run}", MULRAN_TEST, poses, seed=2 + k)
    return root


# -- KITTI -------------------------------------------------------------------------------------
KITTI_PATH = [(0, 0), (10, 0), (20, 0), (20, 10), (10, 10), (0.5, 0.5), (0, 10), (1, 0)]
KITTI_TR = [0, -1, 0, 0.1, 0, 0, -1, -0.2, 1, 0, 0, -0.3]  # velodyne -> camera, with an offset


def write_kitti(root: Path, seq: str = "00", path=KITTI_PATH, calib: bool = True) -> Path:
    """Scans 10 s apart; camera poses place the *camera* on the ground plane (x, z)."""
    seq_dir = root / "sequences" / seq
    (seq_dir / "velodyne").mkdir(parents=True, exist_ok=True)
    (root / "poses").mkdir(exist_ok=True)
    for k, p in enumerate(path):
        raw_scan(p, 500 + k).tofile(seq_dir / "velodyne" / f"{k:06d}.bin")
    (seq_dir / "times.txt").write_text("".join(f"{10.0 * k:.6e}\n" for k in range(len(path))))
    rows = [[1, 0, 0, x, 0, 1, 0, 0, 0, 0, 1, z] for z, x in path]  # stored [northing=z, east=x]
    (root / "poses" / f"{seq}.txt").write_text(
        "".join(" ".join(f"{v:.6e}" for v in r) + "\n" for r in rows)
    )
    if calib:
        (seq_dir / "calib.txt").write_text(
            "P0: " + " ".join(["0"] * 12) + "\nTr: " + " ".join(map(str, KITTI_TR)) + "\n"
        )
    return root


# -- PointNetVLAD benchmark_datasets -------------------------------------------------------------
P1 = (5735712.768124, 620084.402381)  # an Oxford test-region centre


def write_oxford(root: Path, runs: int = 2) -> Path:
    """Each run: training submaps along a line, 4 of them inside test region P1 (excluded), and
    test submaps, 3 inside P1 (queries) and 2 outside (database only)."""
    n0, e0 = P1
    train = [(n0 - 400 + 4 * k, e0) for k in range(8)] + [(n0 + 4 * k, e0) for k in range(4)]
    test = [(n0 + 10 * k, e0) for k in range(3)] + [(n0 - 400, e0), (n0 - 380, e0)]
    for r in range(runs):
        run = f"2014-05-{10 + r:02d}-12-00-00"
        write_run(root, "oxford", run, train, "pointcloud_20m_10overlap",
                  "pointcloud_locations_20m_10overlap.csv", seed=10 + r)  # fmt: skip
        write_run(root, "oxford", run, test, seed=20 + r)
    return root


UNIVERSITY = (363621.292362, 142864.19756)
RESIDENTIAL = (360895.486453, 144999.915143)


def write_inhouse(root: Path, runs: int = 2) -> Path:
    env = "inhouse_datasets"
    for r in range(1, runs + 1):
        for area, (n0, e0) in (("residential", RESIDENTIAL), ("university", UNIVERSITY)):
            train = [(n0 - 400 + 4 * k, e0) for k in range(6)] + [
                (n0 + 4 * k, e0) for k in range(3)
            ]
            write_run(root, env, f"{area}_run{r}", train, "pointcloud_25m_10",
                      "pointcloud_centroids_10.csv", seed=r)  # fmt: skip
            test = [(n0 + 10 * k, e0) for k in range(3)] + [(n0 - 400, e0)]
            write_run(root, env, f"{area}_run{r}", test, "pointcloud_25m_25",
                      "pointcloud_centroids_25.csv", seed=40 + r)  # fmt: skip
        business = [(370000.0 + 10 * k, 140000.0) for k in range(3)]
        write_run(root, env, f"business_run{r}", business, "pointcloud_25m_25",
                  "pointcloud_centroids_25.csv", seed=60 + r)  # fmt: skip
    return root


# -- Wild-Places -------------------------------------------------------------------------------
# (x, y) of each submap, 100 s apart: four training places (outside every test region and buffer
# of Venman; Karawatha's too), one inside Venman's buffer circle B1 (Karawatha: training), then
# a loop in test region P3 (Karawatha: P4) that comes back to (0, 0) 600 s later (a revisit).
WILDPLACES_PATH = [(200, 100), (202, 100), (230, 100), (232, 100), (-80, 40),
                   (0, 0), (40, 0), (80, 0), (120, -20), (80, 1), (40, 1), (1, 0)]  # fmt: skip
WILDPLACES_T0 = 1_624_000_000.0


def write_wildplaces(root: Path, forests=("V", "K"), path=WILDPLACES_PATH) -> Path:
    """``ROOT/<V|K>-0N/Clouds_downsampled/<time>.bin`` + ``submap_poses.csv`` (v3.0 layout)."""
    for prefix in forests:
        for k, seq in enumerate(("01", "02", "03", "04")):
            folder = root / f"{prefix}-{seq}"
            (folder / "Clouds_downsampled").mkdir(parents=True, exist_ok=True)
            rows = ["%time,x,y,z,qx,qy,qz,qw"]
            for i, (x, y) in enumerate(path):
                t = f"{WILDPLACES_T0 + 100.0 * i + 0.25 * k:.6f}"
                jitter = 0.3 * k  # the sequences pass within a metre of each other
                raw_scan((x, y), 1000 * k + i).tofile(folder / "Clouds_downsampled" / f"{t}.bin")
                rows.append(f"{t},{x + jitter},{y},0.0,0,0,0,1")
            (folder / "submap_poses.csv").write_text("\n".join(rows) + "\n")
    return root


# -- HeLiPR ------------------------------------------------------------------------------------
HELIPR_TRAIN = [(0, 0), (5, 0), (10, 0), (40, 0), (45, 0)]
HELIPR_TEST = [(0, 0), (20, 0), (40, 0), (60, 0)]
HELIPR_T0_NS = 1_690_000_000_000_000_000


def _helipr_folder(folder: Path, positions, seed: int) -> list[tuple[float, float]]:
    (folder / "LiDAR").mkdir(parents=True, exist_ok=True)
    rows = ["timestamp,x,y,z,qx,qy,qz,qw"]
    for i, (x, y) in enumerate(positions):
        t = HELIPR_T0_NS + i * 2_000_000_000 + seed
        raw_scan((x, y), seed * 100 + i).tofile(folder / "LiDAR" / f"{t}.bin")
        rows.append(f"{t},{x},{y},0,0,0,0,1")
    (folder / "trajectory.csv").write_text("\n".join(rows) + "\n")
    return list(positions)


def write_helipr(root: Path, sensors=("Aeva", "Avia", "Ouster", "Velodyne")) -> Path:
    """``ROOT/data_validation/<Loc><NN>-<Sensor>/`` for Roundabout01-02 (training) and Town01-02
    (test), and Town's overlap matrix: overlap 1 - distance / 10 m (> 0.5 within 5 m)."""
    seq_root = root / "data_validation"
    for s, sensor in enumerate(sensors):
        for n in ("01", "02"):
            _helipr_folder(seq_root / f"Roundabout{n}-{sensor}", HELIPR_TRAIN, 10 * s + int(n))
    town = []
    for n in ("01", "02"):
        for s, sensor in enumerate(sorted(sensors)):
            shift = 0.5 * int(n)  # sequence 02 runs half a metre beside 01
            path = [(x + shift, y) for x, y in HELIPR_TEST]
            town += _helipr_folder(seq_root / f"Town{n}-{sensor}", path, 50 + 10 * s + int(n))
    # written in sorted folder-name order (n, then sensor), the matrix's order
    xy = np.array(town, float)
    overlap = np.clip(1.0 - np.linalg.norm(xy[:, None] - xy[None], axis=2) / 10.0, 0.0, 1.0)
    (root / "data_overlap").mkdir(parents=True, exist_ok=True)
    np.savetxt(root / "data_overlap" / "overlap_matrix_validation_Town.txt", overlap, fmt="%.4f")
    return root
