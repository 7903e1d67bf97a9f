"""Wild-Places and HeLiPR: preparation from fixtures the tests write in each dataset's published
layout, their bad inputs, their own metrics on hand-made cases with known answers, and the
`wildplaces` and `cross-sensor` protocols trained and evaluated end to end."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from real_fixtures import WILDPLACES_PATH, write_helipr, write_wildplaces
from test_real_datasets import _fails, _ok
from test_real_datasets import _run_once as _once

from clpr.data.artifacts import environment_root, load_eval_set, load_training_set, read_index
from clpr.data.overlap import load_overlap
from clpr.data.records import Neighbours
from clpr.datasets.wildplaces import FORESTS
from clpr.eval.benchmarks import cross_sensor, inter_sequence, intra_sequence

TINY_TRAINING = ["method.name=kdf", "optim.epochs=1", "optim.initial_epochs=1",
                 "batch.initial=4", "memory.pairs=4", "eval.batch=8"]  # fmt: skip


def _copy(source, tmp_path, name):
    """A copy of a fixture root that a test may damage."""
    root = tmp_path / name
    shutil.copytree(source, root)
    return root


@pytest.fixture(scope="module")
def wildplaces_root(tmp_path_factory):
    return write_wildplaces(tmp_path_factory.mktemp("wildplaces"))


@pytest.fixture(scope="module")
def wildplaces_prepared(wildplaces_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("wp") / "prepared"
    _once(["prepare", "wildplaces", wildplaces_root, "--out", out])
    return out


@pytest.fixture(scope="module")
def helipr_root(tmp_path_factory):
    return write_helipr(tmp_path_factory.mktemp("helipr"))


@pytest.fixture(scope="module")
def helipr_prepared(helipr_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("he") / "prepared"
    _once(["prepare", "helipr", helipr_root, "--out", out])
    return out


# -- Wild-Places -------------------------------------------------------------------------------
def test_wildplaces_trains_outside_test_regions_and_buffers_and_queries_inside(
    wildplaces_prepared,
):
    index = read_index(wildplaces_prepared)
    entry = index["environments"]["venman"]
    root = environment_root(index, "venman")
    ts = load_training_set(wildplaces_prepared / entry["train"], root)
    # sequences 01 and 02 only; the four training places each, not the buffer one (B1)
    assert sorted(set(ts.run_names)) == ["V-01", "V-02"] and len(ts) == 8
    assert FORESTS["venman"].split(np.array([[-80.0, 40.0]]))[0] == "buffer"
    assert set(np.round(ts.positions[:, 1]).astype(int)) == {200, 202, 230, 232}  # easting = x
    assert all(len(ts.positives[i]) >= 1 for i in range(len(ts)))  # 3 m: the other sequence
    es = load_eval_set(wildplaces_prepared / entry["eval"], root)
    assert [r.name for r in es.runs] == ["V-01", "V-02", "V-03", "V-04"]
    assert all(len(r) == len(WILDPLACES_PATH) for r in es.runs)  # every submap in the database
    queries = es.matches[(0, 1)].counts() > 0
    assert queries.sum() == 7 and not queries[:5].any()  # the loop in P3, nothing else
    assert entry["benchmark"] == {"name": "wildplaces", "intra_runs": ["V-03", "V-04"],
                                  "intra_world_m": 3.0, "intra_time_s": 600.0}  # fmt: skip
    assert entry["options"]["ground"] == "none" and entry["options"]["crop_radius"] == 30.0
    # Karawatha's buffers are elsewhere: the submap at (-80, 40) trains there
    kts = load_training_set(wildplaces_prepared / index["environments"]["karawatha"]["train"],
                            environment_root(index, "karawatha"))  # fmt: skip
    assert len(kts) == 10


def test_wildplaces_bad_inputs_name_the_file_and_leave_nothing(
    wildplaces_root, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "out"

    argv = lambda root: ["prepare", "wildplaces", root, "--env", "Venman", "--out", out]  # noqa: E731
    root = _copy(wildplaces_root, tmp_path, "truncated")
    cloud = sorted((root / "V-02/Clouds_downsampled").glob("*.bin"))[3]
    cloud.write_bytes(cloud.read_bytes()[:-5])
    err = _fails(monkeypatch, capsys, argv(root))
    assert cloud.name in err and "float32" in err
    root = _copy(wildplaces_root, tmp_path, "short-poses")
    poses = root / "V-03/submap_poses.csv"
    poses.write_text("\n".join(poses.read_text().splitlines()[:-1]) + "\n")
    err = _fails(monkeypatch, capsys, argv(root))
    assert "V-03/submap_poses.csv" in err and "11 pose rows for 12 clouds" in err
    root = _copy(wildplaces_root, tmp_path, "missing-sequence")
    shutil.rmtree(root / "V-04")
    assert "V-04: sequence folder not found" in _fails(monkeypatch, capsys, argv(root))
    root = _copy(wildplaces_root, tmp_path, "old-release")
    (root / "V-01/submap_poses.csv").rename(root / "V-01/poses_aligned.csv")
    assert "v1/v2 release" in _fails(monkeypatch, capsys, argv(root))
    root = _copy(wildplaces_root, tmp_path, "nan")
    poses = root / "V-01/submap_poses.csv"
    lines = poses.read_text().splitlines()
    fields = lines[2].split(",")
    lines[2] = ",".join([fields[0], "nan", *fields[2:]])  # x of the second submap
    poses.write_text("\n".join(lines) + "\n")
    assert "row 3: non-finite" in _fails(monkeypatch, capsys, argv(root))
    err = _fails(monkeypatch, capsys, ["prepare", "wildplaces", wildplaces_root, "--env",
                                       "Samford", "--out", out])  # fmt: skip
    assert "unknown Wild-Places forest 'samford'" in err
    assert not out.exists()


def test_geometry_options_are_checked_and_recorded(wildplaces_root, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    base = ["prepare", "wildplaces", wildplaces_root, "--env", "Venman", "--out", out]
    assert "--crop-radius must be > 0" in _fails(monkeypatch, capsys, [*base, "--crop-radius", 0])
    assert "--ground must be none or ransac" in _fails(monkeypatch, capsys,
                                                       [*base, "--ground", "flat"])  # fmt: skip
    assert "exceeds --max-range" in _fails(monkeypatch, capsys,
                                           [*base, "--crop-radius", 90])  # fmt: skip
    assert "takes no --position" in _fails(monkeypatch, capsys, [*base, "--position", "camera"])
    assert not out.exists()
    _ok(monkeypatch, capsys, [*base, "--crop-radius", 20, "--ground", "ransac"])
    options = read_index(out)["environments"]["venman"]["options"]
    assert options == {"crop_radius": 20.0, "max_range": 80.0, "ground": "ransac", "voxel": 0.3}


def test_wildplaces_protocol_trains_and_clpr_eval_adds_its_own_metrics(
    wildplaces_prepared, tmp_path, monkeypatch, capsys
):
    run = tmp_path / "run"
    _ok(monkeypatch, capsys, ["train", "--protocol", "wildplaces", "--prepared",
                              wildplaces_prepared, "--out", run, *TINY_TRAINING])  # fmt: skip
    recall = json.loads((run / "recall_matrix.json").read_text())
    assert recall["environments"] == ["venman", "karawatha"]
    out = _ok(monkeypatch, capsys, ["eval", run, "--prepared", wildplaces_prepared, "--out",
                                    tmp_path / "eval"])  # fmt: skip
    assert "the benchmarks' own evaluation" in out
    rows = json.loads((tmp_path / "eval.json").read_text())["benchmarks"]
    names = [r["evaluation"] for r in rows]
    assert names == [
        "karawatha inter-sequence",
        "K-03 intra-sequence",
        "K-04 intra-sequence",
        "venman inter-sequence",
        "V-03 intra-sequence",
        "V-04 intra-sequence",
    ]
    clpr = {r["env"]: r["recall_at_1"] for r in json.loads((tmp_path / "eval.json").read_text())[
        "results"]}  # fmt: skip
    inter = {r["evaluation"].split()[0]: r for r in rows if "inter" in r["evaluation"]}
    for env in ("venman", "karawatha"):  # the same pairs and matches: the same Recall@1
        assert inter[env]["recall_at_1"] == pytest.approx(clpr[env])
        assert inter[env]["mrr"] >= inter[env]["recall_at_1"] - 1e-9
    for r in rows:
        if "intra" in r["evaluation"]:
            assert r["revisits"] == 1 and r["queries"] == 6  # submaps >= 600 s after the start


# -- HeLiPR ------------------------------------------------------------------------------------
def test_helipr_matrix_indices_follow_sorted_folders_and_overlaps_become_matches(
    helipr_prepared,
):
    index = read_index(helipr_prepared)
    assert sorted(index["environments"]) == [
        "helipr_aeva", "helipr_avia", "helipr_ouster", "helipr_velodyne"]  # fmt: skip
    root = environment_root(index, "helipr_ouster")
    truth = load_overlap(root / index["environments"]["helipr_ouster"]["benchmark"]["overlap"])
    # Town01-Aeva 0-3, -Avia 4-7, -Ouster 8-11, -Velodyne 12-15, Town02-Aeva 16-19, ...
    assert truth.runs == ["Town01-Ouster", "Town02-Ouster"]
    assert [list(m) for m in truth.matrix_index] == [[8, 9, 10, 11], [24, 25, 26, 27]]
    # the same place in every folder (0.5 m apart at most) overlaps > 0.5; 20 m apart does not
    assert list(truth.positives[0]) == [0, 4, 8, 12, 16, 20, 24, 28]
    ts = load_training_set(helipr_prepared / index["environments"]["helipr_ouster"]["train"], root)
    assert sorted(set(ts.run_names)) == ["Roundabout01-Ouster", "Roundabout02-Ouster"]


def test_helipr_bad_inputs_name_the_file_and_leave_nothing(
    helipr_root, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "out"

    argv = lambda root: ["prepare", "helipr", root, "--sensors", "Ouster", "--out", out]  # noqa: E731
    root = _copy(helipr_root, tmp_path, "truncated")
    scan = sorted((root / "data_validation/Town02-Ouster/LiDAR").glob("*.bin"))[1]
    scan.write_bytes(scan.read_bytes()[:-3])
    err = _fails(monkeypatch, capsys, argv(root))
    assert scan.name in err and "float32" in err
    root = _copy(helipr_root, tmp_path, "short-trajectory")
    trajectory = root / "data_validation/Roundabout01-Ouster/trajectory.csv"
    trajectory.write_text("\n".join(trajectory.read_text().splitlines()[:-1]) + "\n")
    err = _fails(monkeypatch, capsys, argv(root))
    assert "Roundabout01-Ouster/trajectory.csv: 4 rows for 5 scans" in err
    root = _copy(helipr_root, tmp_path, "no-overlap")
    (root / "data_overlap/overlap_matrix_validation_Town.txt").unlink()
    assert "overlap matrix not found" in _fails(monkeypatch, capsys, argv(root))
    root = _copy(helipr_root, tmp_path, "short-row")
    matrix = root / "data_overlap/overlap_matrix_validation_Town.txt"
    lines = matrix.read_text().splitlines()
    lines[9] = " ".join(lines[9].split()[:-1])
    matrix.write_text("\n".join(lines) + "\n")
    assert "row 10: 31 values, expected 32" in _fails(monkeypatch, capsys, argv(root))
    matrix.write_text("\n".join(lines[:9]) + "\n")
    assert "9 rows, expected 32" in _fails(monkeypatch, capsys, argv(root))
    assert "unknown HeLiPR sensor 'hesai'" in _fails(monkeypatch, capsys, [
        "prepare", "helipr", helipr_root, "--sensors", "Hesai", "--out", out])  # fmt: skip
    assert "a location trains or tests, not both" in _fails(monkeypatch, capsys, [
        *argv(helipr_root), "--train-location", "Town"])  # fmt: skip
    assert not out.exists()


def test_cross_sensor_protocol_trains_and_clpr_eval_adds_helipr_recall(
    helipr_prepared, tmp_path, monkeypatch, capsys
):
    run = tmp_path / "run"
    _ok(monkeypatch, capsys, ["train", "--protocol", "cross-sensor", "--prepared",
                              helipr_prepared, "--out", run, *TINY_TRAINING])  # fmt: skip
    recall = json.loads((run / "recall_matrix.json").read_text())
    assert recall["environments"] == [f"helipr_{s}" for s in ("ouster", "velodyne", "aeva", "avia")]
    _ok(monkeypatch, capsys, ["eval", run, "--prepared", helipr_prepared, "--out",
                              tmp_path / "eval"])  # fmt: skip
    rows = {r["evaluation"]: r for r in json.loads((tmp_path / "eval.json").read_text())[
        "benchmarks"]}  # fmt: skip
    assert len([k for k in rows if "->" in k]) == 12  # every ordered pair of the four sensors
    narrow = rows["Ouster - Narrow"]
    assert narrow["recall_at_1"] == pytest.approx(
        np.mean([rows["Ouster -> Aeva"]["recall_at_1"], rows["Ouster -> Avia"]["recall_at_1"]])
    )
    assert all(r["queries"] == 8 for k, r in rows.items() if "->" in k)  # 2 sequences x 4 places


# -- the metrics on hand-made cases ------------------------------------------------------------
def test_wildplaces_mrr_counts_only_queries_found_in_the_top_25():
    rng = np.random.default_rng(0)
    database = rng.normal(size=(30, 8)).astype(np.float32)
    order = np.argsort(np.linalg.norm(database - database[0], axis=1))  # ranks around scan 0
    queries = np.stack([database[0], database[0], database[0]])
    truth = Neighbours.from_lists([[order[0]], [order[1]], [order[26]]])  # ranks 1, 2 and 27
    result = inter_sequence([database, queries], {(1, 0): truth, (0, 1): Neighbours.from_lists(
        [[] for _ in range(30)])})  # fmt: skip
    assert result["pairs"] == 1
    assert result["recall_at_1"] == pytest.approx(100 / 3)
    assert result["mrr"] == pytest.approx((1 + 1 / 2) / 2 * 100)  # the rank-27 query adds nothing


def test_wildplaces_intra_sequence_recall_and_max_f1_by_hand():
    t = np.array([0.0, 100.0, 700.0, 800.0])
    xy = np.array([[0, 0], [50, 0], [1, 0], [50, 10]], float)
    emb = np.array([[1, 0], [0, 1], [0.8, 0.6], [0.6, 0.8]])
    # queries >= 600 s in: 700 s (database 0 and 100 s; a revisit of (0, 0), found at cosine
    # distance 0.2) and 800 s (database 0-700 s, no scan within 3 m; its top-1 at 0.04 is a
    # false positive above that threshold): F1 = 2/3 for thresholds above 0.2, 0 below
    result = intra_sequence(emb, xy, t, world_m=3.0, time_s=600.0)
    assert result == {"recall_at_1": 100.0, "max_f1": pytest.approx(200 / 3), "revisits": 1,
                      "queries": 2}  # fmt: skip


def test_helipr_cross_sensor_recall_at_1_and_5_by_hand():
    database = np.eye(3, dtype=np.float32)
    queries = np.array([[1, 0, 0], [0, 1, 0.5], [0, 0, 1]], np.float32)
    truth = Neighbours.from_lists([[0], [2], []])  # the third query has no true match
    result = cross_sensor(database, queries, truth)
    assert result == {"recall_at_1": 50.0, "recall_at_5": 100.0, "queries": 2}


def test_helipr_refuses_a_normalised_scan_instead_of_mangling_it(
    helipr_root, tmp_path, monkeypatch, capsys
):
    root = _copy(helipr_root, tmp_path, "normalised")
    scan = sorted((root / "data_validation/Town01-Ouster/LiDAR").glob("*.bin"))[0]
    points = np.fromfile(scan, "<f4").reshape(-1, 4)
    points[:, :3] /= np.abs(points[:, :3]).max()
    points.tofile(scan)
    err = _fails(monkeypatch, capsys, ["prepare", "helipr", root, "--sensors", "Ouster", "--out",
                                       tmp_path / "out"])  # fmt: skip
    assert scan.name in err and "not a metric scan" in err and not (tmp_path / "out").exists()


def test_the_training_free_baseline_reports_the_benchmarks_own_metrics_too(
    wildplaces_prepared, monkeypatch, capsys
):
    out = _ok(monkeypatch, capsys, ["baseline", wildplaces_prepared])
    assert "ring_height descriptor" in out and "the benchmarks' own evaluation" in out
    assert "venman inter-sequence" in out and "K-04 intra-sequence" in out
