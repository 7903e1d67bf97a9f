"""InCloud / PointNetVLAD pickles, written here in their real format (class path and all)."""

import pickle
import sys
import types

import numpy as np
import pytest
from conftest import write_run

from clpr.data.layout import MULRAN_THRESHOLDS, OXFORD_THRESHOLDS
from clpr.data.legacy_pickles import (
    read_eval_pickles,
    read_sequence_pickle,
    read_training_pickle,
    reroot,
)
from clpr.errors import ClprError


@pytest.fixture
def incloud_module(monkeypatch):
    """A stand-in for InCloud's ``datasets.oxford`` so pickles carry the real class path."""
    pkg, mod = types.ModuleType("datasets"), types.ModuleType("datasets.oxford")

    class TrainingTuple:
        def __init__(self, id, timestamp, rel_scan_filepath, positives, non_negatives, position):
            self.id, self.timestamp = id, timestamp
            self.rel_scan_filepath, self.positives = rel_scan_filepath, positives
            self.non_negatives, self.position = non_negatives, position

    TrainingTuple.__module__ = "datasets.oxford"
    TrainingTuple.__qualname__ = "TrainingTuple"
    mod.TrainingTuple = TrainingTuple
    pkg.oxford = mod
    monkeypatch.setitem(sys.modules, "datasets", pkg)
    monkeypatch.setitem(sys.modules, "datasets.oxford", mod)
    return TrainingTuple


def test_incloud_training_pickle_with_absolute_paths(tmp_path, incloud_module, monkeypatch):
    root = tmp_path / "benchmark_datasets"
    stamps = write_run(
        root, "oxford", "2014-05-19", [[0, 0], [4, 0], [90, 0]], folder="pointcloud_20m_10overlap"
    )
    foreign = "/home/someone/data/benchmark_datasets/oxford/2014-05-19/pointcloud_20m_10overlap"
    tuples = {
        i: incloud_module(
            i,
            t,
            f"{foreign}/{t}.bin",
            np.array([1 - i] if i < 2 else []),
            np.array([0, 1] if i < 2 else [2]),
            np.array([i * 4.0, 0.0]),
        )
        for i, t in enumerate(stamps)
    }
    path = tmp_path / "Oxford_train_queries.pickle"
    path.write_bytes(pickle.dumps(tuples))
    monkeypatch.delitem(sys.modules, "datasets.oxford")  # clpr must not need InCloud's code
    monkeypatch.delitem(sys.modules, "datasets")
    ts = read_training_pickle(path, root, "oxford", OXFORD_THRESHOLDS)
    assert ts.rel_paths[0] == f"oxford/2014-05-19/pointcloud_20m_10overlap/{stamps[0]}.bin"
    assert ts.positives[0].tolist() == [1] and ts.non_negatives[2].tolist() == [2]
    assert ts.timestamps.tolist() == stamps


def test_original_pointnetvlad_dict_pickle_negatives_become_non_negatives(tmp_path):
    root = tmp_path / "r"
    stamps = write_run(root, "oxford", "run", [[0, 0], [3, 0], [200, 0]])
    entries = {
        i: {
            "query": f"oxford/run/pointcloud_20m/{t}.bin",
            "positives": [1 - i] if i < 2 else [],
            "negatives": [2] if i < 2 else [0, 1],
        }
        for i, t in enumerate(stamps)
    }
    entries = {i: {**e, "northing": 0.0, "easting": 0.0} for i, e in entries.items()}
    path = tmp_path / "train.pickle"
    path.write_bytes(pickle.dumps(entries))
    ts = read_training_pickle(path, root, "oxford", OXFORD_THRESHOLDS)
    assert ts.non_negatives[0].tolist() == [0, 1] and ts.non_negatives[2].tolist() == [2]


def test_eval_pickles_multi_session(tmp_path):
    root = tmp_path / "r"
    a = write_run(root, "oxford", "a", [[0, 0], [100, 0]])
    b = write_run(root, "oxford", "b", [[10, 0], [400, 0]], t0=5_000_000)
    db = [
        {
            i: {"query": f"/abs/oxford/a/pointcloud_20m/{t}.bin", "northing": n, "easting": 0.0}
            for i, (t, n) in enumerate(zip(a, [0.0, 100.0]))
        },
        {
            i: {"query": f"/abs/oxford/b/pointcloud_20m/{t}.bin", "northing": n, "easting": 0.0}
            for i, (t, n) in enumerate(zip(b, [10.0, 400.0]))
        },
    ]
    query = [
        {i: {**db[0][i], 1: [0] if i == 0 else []} for i in db[0]},
        {i: {**db[1][i], 0: [0] if i == 0 else []} for i in db[1]},
    ]
    (tmp_path / "db.pickle").write_bytes(pickle.dumps(db))
    (tmp_path / "q.pickle").write_bytes(pickle.dumps(query))
    es = read_eval_pickles(
        tmp_path / "db.pickle", tmp_path / "q.pickle", root, "oxford", OXFORD_THRESHOLDS
    )
    assert es.matches[(0, 1)][0].tolist() == [0] and es.matches[(1, 0)][1].tolist() == []
    assert es.runs[1].rel_paths[1] == f"oxford/b/pointcloud_20m/{b[1]}.bin"


def test_mulran_sequence_pickle_seconds_to_microseconds(tmp_path):
    root = tmp_path / "r"
    stamps = write_run(root, "DCC", "02", [[0, 0], [1, 0]])
    seq = {
        i: {
            "query": f"DCC/02/pointcloud_20m/{t}.bin",
            "northing": float(i),
            "easting": 0.0,
            "timestamp": 1567000000.5 + i,
        }
        for i, t in enumerate(stamps)
    }
    (tmp_path / "DCC_02.pickle").write_bytes(pickle.dumps(seq))
    es = read_sequence_pickle(tmp_path / "DCC_02.pickle", root, "DCC", MULRAN_THRESHOLDS)
    assert es.style == "single_session" and es.runs[0].timestamps[1] == 1567000001500000


def test_pickle_with_foreign_code_is_refused(tmp_path):
    class Evil:
        def __reduce__(self):
            return (print, ("owned",))

    path = tmp_path / "evil.pickle"
    path.write_bytes(pickle.dumps({0: Evil()}))
    with pytest.raises(ClprError, match="refusing to load builtins.print"):
        read_training_pickle(path, tmp_path, "x", OXFORD_THRESHOLDS)


def test_reroot_reports_unresolvable_paths(tmp_path):
    with pytest.raises(ClprError, match="not found under"):
        reroot("/elsewhere/oxford/run/1.bin", tmp_path, tmp_path / "p.pickle")


def test_pointnetvlad_subset_query_pickles_as_generate_test_sets_writes_them(tmp_path):
    """generate_test_sets.py: database = every scan of a run, queries = the scans inside the
    test regions (keys renumbered 0..m-1), each with the indices of its matches within 25 m in
    *every* run's database, its own included."""
    from clpr.eval.retrieval import multi_session_recall

    root = tmp_path / "r"
    north = {"a": [0.0, 50.0, 100.0, 300.0], "b": [10.0, 60.0, 290.0, 900.0]}
    stamps = {
        "a": write_run(root, "oxford", "a", [[n, 0] for n in north["a"]]),
        "b": write_run(root, "oxford", "b", [[n, 0] for n in north["b"]], t0=9_000_000),
    }
    in_test = lambda n: n < 70 or 280 < n < 320  # noqa: E731  (the test regions)
    db, queries = [], []
    for run in ("a", "b"):
        db.append(
            {
                i: {
                    "query": f"/home/u/oxford/{run}/pointcloud_20m/{t}.bin",
                    "northing": n,
                    "easting": 0.0,
                }
                for i, (t, n) in enumerate(zip(stamps[run], north[run]))
            }
        )
    for q in range(2):
        test = [i for i in db[q] if in_test(db[q][i]["northing"])]
        entries = {}
        for key, i in enumerate(test):
            entry = dict(db[q][i])
            for j, other in enumerate(db):
                entry[j] = [k for k in other if abs(other[k]["northing"] - entry["northing"]) <= 25]
            entries[key] = entry
        queries.append(entries)
    assert len(queries[0]) == 3 and len(queries[1]) == 3  # subsets, renumbered
    (tmp_path / "db.pickle").write_bytes(pickle.dumps(db))
    (tmp_path / "q.pickle").write_bytes(pickle.dumps(queries))
    es = read_eval_pickles(
        tmp_path / "db.pickle", tmp_path / "q.pickle", root, "oxford", OXFORD_THRESHOLDS
    )
    assert [len(r) for r in es.runs] == [4, 4]  # the databases
    # run a's query 1 (northing 50) is scan 1 of run a; its match in b is scan 1 (60)
    a_to_b = [es.matches[(0, 1)][i].tolist() for i in range(4)]
    assert a_to_b == [[0], [1], [], [2]]  # scan 2 (100 m) is outside the test regions
    b_to_a = [es.matches[(1, 0)][i].tolist() for i in range(4)]
    assert b_to_a == [[0], [1], [3], []]
    assert (0, 0) not in es.matches and (1, 1) not in es.matches
    assert es.num_queries() == 6
    # descriptors = northing: every query's top-1 is its true match
    emb = [np.array(north[r], np.float32)[:, None] for r in ("a", "b")]
    assert multi_session_recall(emb, es.matches).recall_at_k[0] == pytest.approx(100.0)
    # a query that is no scan of its run's database is refused, naming the file
    queries[1][0] = {**queries[1][0], "query": "/home/u/oxford/b/pointcloud_20m/1.bin"}
    (tmp_path / "q.pickle").write_bytes(pickle.dumps(queries))
    with pytest.raises(ClprError, match=r"q\.pickle: run 1 query 0 .* not a scan"):
        read_eval_pickles(
            tmp_path / "db.pickle", tmp_path / "q.pickle", root, "oxford", OXFORD_THRESHOLDS
        )
