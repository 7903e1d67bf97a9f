import json

import numpy as np
import pytest
from conftest import write_run

from clpr.data import artifacts
from clpr.data.layout import OXFORD_THRESHOLDS
from clpr.data.pointnetvlad import list_run
from clpr.data.tuples import build_eval_set, build_training_set
from clpr.errors import ClprError

CSV = "pointcloud_locations_20m.csv"


@pytest.fixture
def dataset(tmp_path):
    root = tmp_path / "root"
    write_run(root, "env", "r1", [[0, 0], [5, 0], [60, 0]], seed=1)
    write_run(root, "env", "r2", [[1, 0], [58, 0]], seed=2, t0=9_000_000)
    runs = [list_run(root, "env", r, "pointcloud_20m", CSV) for r in ("r1", "r2")]
    csvs = [f"env/{r}/{CSV}" for r in ("r1", "r2")]
    return root, runs, csvs


def test_training_and_eval_sets_round_trip(dataset, tmp_path):
    root, runs, csvs = dataset
    ts = build_training_set("env", runs, OXFORD_THRESHOLDS)
    es = build_eval_set("env", "multi_session", runs, OXFORD_THRESHOLDS)
    artifacts.save_training_set(
        tmp_path / "t.npz", ts, csvs, artifacts.inputs_hash(root, csvs, ts.rel_paths)
    )
    artifacts.save_eval_set(
        tmp_path / "e.npz",
        es,
        csvs,
        artifacts.inputs_hash(root, csvs, [p for r in es.runs for p in r.rel_paths]),
    )
    ts2 = artifacts.load_training_set(tmp_path / "t.npz", root)
    es2 = artifacts.load_eval_set(tmp_path / "e.npz", root)
    assert ts2.rel_paths == ts.rel_paths and ts2.thresholds == OXFORD_THRESHOLDS
    assert [ts2.positives[i].tolist() for i in range(len(ts2))] == [
        ts.positives[i].tolist() for i in range(len(ts))
    ]
    assert es2.matches.keys() == es.matches.keys()
    assert es2.matches[(1, 0)][0].tolist() == es.matches[(1, 0)][0].tolist() == [0, 1]
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporaries


def _saved(dataset, tmp_path):
    root, runs, csvs = dataset
    ts = build_training_set("env", runs, OXFORD_THRESHOLDS)
    path = tmp_path / "t.npz"
    artifacts.save_training_set(path, ts, csvs, artifacts.inputs_hash(root, csvs, ts.rel_paths))
    return root, path


def test_changed_inputs_make_the_artifact_stale(dataset, tmp_path):
    root, path = _saved(dataset, tmp_path)
    csv = root / "env/r1" / CSV
    csv.write_text(csv.read_text().replace("5.000000", "7.000000"))
    with pytest.raises(ClprError, match="stale artifact: the scans or CSVs .* changed"):
        artifacts.load_training_set(path, root)
    artifacts.load_training_set(path)  # without a root the inputs are not checked


def test_other_schema_version_is_refused(dataset, tmp_path, monkeypatch):
    _, path = _saved(dataset, tmp_path)
    monkeypatch.setattr(artifacts, "SCHEMA_VERSION", artifacts.SCHEMA_VERSION + 1)
    with pytest.raises(ClprError, match="stale artifact \\(schema v1"):
        artifacts.load_training_set(path)


def test_truncated_or_wrong_kind_of_artifact_is_refused(dataset, tmp_path):
    _, path = _saved(dataset, tmp_path)
    with pytest.raises(ClprError, match="is a 'clpr.training_set' artifact, expected"):
        artifacts.load_eval_set(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ClprError, match="unreadable prepared artifact"):
        artifacts.load_training_set(path)
    with pytest.raises(ClprError, match="not found; run clpr prepare"):
        artifacts.load_training_set(tmp_path / "missing.npz")


def test_meta_records_thresholds_and_hash(dataset, tmp_path):
    _, path = _saved(dataset, tmp_path)
    with np.load(path) as npz:
        meta = json.loads(str(npz["meta"]))
    assert meta["thresholds"]["train_negative_m"] == 50.0 and len(meta["inputs_sha256"]) == 64
