"""``clpr prepare oxford ROOT``: Oxford RobotCar as PointNetVLAD's ``benchmark_datasets``.

Expected tree (ROOT = benchmark_datasets)::

    ROOT/oxford/<run>/pointcloud_20m_10overlap/<timestamp>.bin   training submaps (~10 m apart)
    ROOT/oxford/<run>/pointcloud_locations_20m_10overlap.csv
    ROOT/oxford/<run>/pointcloud_20m/<timestamp>.bin             test submaps (disjoint)
    ROOT/oxford/<run>/pointcloud_locations_20m.csv

Split (PointNetVLAD ``generate_training_tuples_baseline.py`` / ``generate_test_sets.py``):
training = every run's overlapping submaps outside the four test regions (10 m / 50 m tuples);
evaluation = the published 23 runs' test submaps, all in the database, queries = those inside the
test regions (25 m). With fewer runs than the full release (a partial download, a fixture),
every run with a test folder is evaluated and the command says so.
"""

from __future__ import annotations

from pathlib import Path

from clpr.data.layout import OXFORD_THRESHOLDS, EnvironmentLayout
from clpr.data.prepare import PreparedEnvironment, PrepareRequest, prepare_environment
from clpr.data.regions import OXFORD_CENTRES, in_regions
from clpr.errors import ClprError
from clpr.registry import register

TRAIN_FOLDER, TRAIN_CSV = "pointcloud_20m_10overlap", "pointcloud_locations_20m_10overlap.csv"
TEST_FOLDER, TEST_CSV = "pointcloud_20m", "pointcloud_locations_20m.csv"
# Indices into the sorted run folders of the 23 evaluation runs (generate_test_sets.py).
PUBLISHED_TEST_RUNS = (5, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 22, 24, 31, 32, 33,
                       38, 39, 43, 44)  # fmt: skip


def run_folders(env_dir: Path, expected: str) -> list[str]:
    if not env_dir.is_dir():
        raise ClprError(f"{env_dir}: not found; expected {expected}")
    runs = sorted(p.name for p in env_dir.iterdir() if p.is_dir() and not p.name.startswith("."))
    if not runs:
        raise ClprError(f"{env_dir}: no run folders; expected {expected}")
    return runs


def with_folder(env_dir: Path, runs: list[str], folder: str, csv: str) -> list[str]:
    return [r for r in runs if (env_dir / r / folder).is_dir() or (env_dir / r / csv).is_file()]


def oxford_layout(root: Path) -> tuple[EnvironmentLayout, str]:
    env_dir = Path(root) / "oxford"
    runs = run_folders(env_dir, "ROOT/oxford/<run>/pointcloud_20m/ (ROOT = benchmark_datasets)")
    train = with_folder(env_dir, runs, TRAIN_FOLDER, TRAIN_CSV)
    test = with_folder(env_dir, runs, TEST_FOLDER, TEST_CSV)
    if len(runs) > max(PUBLISHED_TEST_RUNS):
        test = [runs[i] for i in PUBLISHED_TEST_RUNS]
        note = f"evaluating the published {len(test)} runs"
    else:
        note = f"only {len(runs)} runs (the release has 44+): evaluating all {len(test)} test runs"
    layout = EnvironmentLayout(
        "oxford", "multi_session", OXFORD_THRESHOLDS, tuple(train), tuple(test),
        TRAIN_FOLDER, TRAIN_CSV, TEST_FOLDER, TEST_CSV,
    )  # fmt: skip
    return layout, note


@register("datasets", "oxford")
class OxfordDataset:
    def environments(self, req: PrepareRequest) -> list[str]:
        if req.envs and req.envs != ["oxford"]:
            raise ClprError(f"dataset 'oxford' has one environment, 'oxford'; got {req.envs}")
        return ["oxford"]

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        layout, note = oxford_layout(req.root)
        if req.progress:
            print(f"oxford: {note}")
        outside = lambda positions: ~in_regions(positions, OXFORD_CENTRES)  # noqa: E731
        inside = lambda positions: in_regions(positions, OXFORD_CENTRES)  # noqa: E731
        return {
            "oxford": prepare_environment(req.root, layout, train_keep=outside, query_keep=inside)
        }
