"""``clpr prepare inhouse ROOT``: PointNetVLAD's In-house datasets (NUS business district,
residential area, university sector).

Expected tree (ROOT = benchmark_datasets)::

    ROOT/inhouse_datasets/<area>_run<k>/pointcloud_25m_10/<timestamp>.bin    training submaps
    ROOT/inhouse_datasets/<area>_run<k>/pointcloud_centroids_10.csv
    ROOT/inhouse_datasets/<area>_run<k>/pointcloud_25m_25/<timestamp>.bin    test submaps
    ROOT/inhouse_datasets/<area>_run<k>/pointcloud_centroids_25.csv

with area in business, residential, university (5 runs each). Environments written:
``inhouse`` (training only: residential and university runs outside their test regions, 10 m /
50 m) and the three evaluation sets ``business`` (every scan is a query: the whole business
district is test), ``residential`` and ``university`` (queries inside the test regions), each
multi-session over its area's runs at 25 m. The 4-step protocol averages the three.
"""

from __future__ import annotations

from pathlib import Path

from clpr.data.layout import OXFORD_THRESHOLDS, EnvironmentLayout
from clpr.data.prepare import (
    PreparedEnvironment,
    PrepareRequest,
    chosen_environments,
    prepare_environment,
)
from clpr.data.regions import RESIDENTIAL_CENTRES, UNIVERSITY_CENTRES, in_regions
from clpr.datasets.oxford import run_folders, with_folder
from clpr.errors import ClprError
from clpr.registry import register

ENV_DIR = "inhouse_datasets"
TRAIN_FOLDER, TRAIN_CSV = "pointcloud_25m_10", "pointcloud_centroids_10.csv"
TEST_FOLDER, TEST_CSV = "pointcloud_25m_25", "pointcloud_centroids_25.csv"
REGIONS = {"business": (), "residential": RESIDENTIAL_CENTRES, "university": UNIVERSITY_CENTRES}
ENVIRONMENTS = ("inhouse", *REGIONS)


def _area_runs(runs: list[str], area: str) -> list[str]:
    return [r for r in runs if r.startswith(f"{area}_run")]


def _layout(name, train_runs, test_runs) -> EnvironmentLayout:
    return EnvironmentLayout(
        ENV_DIR, "multi_session", OXFORD_THRESHOLDS, tuple(train_runs), tuple(test_runs),
        TRAIN_FOLDER, TRAIN_CSV, TEST_FOLDER, TEST_CSV,
    )  # fmt: skip


@register("datasets", "inhouse")
class InhouseDataset:
    def environments(self, req: PrepareRequest) -> list[str]:
        given, valid = list(req.envs or []), ", ".join(ENVIRONMENTS)
        return chosen_environments(given, ENVIRONMENTS, "In-house environment", valid)

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        env_dir = Path(req.root) / ENV_DIR
        runs = run_folders(env_dir, f"ROOT/{ENV_DIR}/<area>_run<k>/{TEST_FOLDER}/")
        out = {}
        for env in self.environments(req):
            if env == "inhouse":
                areas = ("residential", "university")
                train = [r for a in areas for r in _area_runs(runs, a)]
                train = with_folder(env_dir, train, TRAIN_FOLDER, TRAIN_CSV)
                if not train:
                    raise ClprError(f"{env_dir}: no residential_run*/university_run* folders")
                centres = RESIDENTIAL_CENTRES + UNIVERSITY_CENTRES
                out[env] = prepare_environment(
                    req.root, _layout(env, train, ()), env,
                    train_keep=lambda p, c=centres: ~in_regions(p, c),
                )  # fmt: skip
                continue
            test = with_folder(env_dir, _area_runs(runs, env), TEST_FOLDER, TEST_CSV)
            if not test:
                raise ClprError(f"{env_dir}: no {env}_run* folders with {TEST_FOLDER}/")
            keep = None
            if REGIONS[env]:
                keep = lambda p, c=REGIONS[env]: in_regions(p, c)  # noqa: E731
            out[env] = prepare_environment(req.root, _layout(env, (), test), env, query_keep=keep)
        return out
