import numpy as np
import pytest

from clpr.data.layout import MULRAN_THRESHOLDS, OXFORD_THRESHOLDS, Thresholds
from clpr.data.pointnetvlad import RunScans
from clpr.data.tuples import build_eval_set, build_training_set
from clpr.errors import ClprError


def _run(name, positions):
    n = len(positions)
    return RunScans(
        name,
        [f"e/{name}/{i}.bin" for i in range(n)],
        np.arange(n, dtype=np.int64),
        np.asarray(positions, float),
    )


def test_positives_exclude_self_and_non_negatives_include_self():
    # Along a line: 0, 6, 30, 49, 120 m. Positive < 10 m, negative > 50 m (Oxford thresholds).
    ts = build_training_set(
        "e",
        [_run("a", [[0, 0], [6, 0], [30, 0]]), _run("b", [[49, 0], [120, 0]])],
        OXFORD_THRESHOLDS,
    )
    assert [ts.positives[i].tolist() for i in range(5)] == [[1], [0], [], [], []]
    assert ts.non_negatives[0].tolist() == [0, 1, 2, 3]
    assert ts.non_negatives[4].tolist() == [4]
    assert ts.runs.tolist() == [0, 0, 0, 1, 1] and ts.run_names == ["a", "b"]
    tup = ts[1]
    assert tup.rel_scan_filepath == "e/a/1.bin" and tup.positives.tolist() == [0]


def test_mulran_thresholds_differ_from_oxford():
    ts = build_training_set("e", [_run("a", [[0, 0], [5, 0], [15, 0], [25, 0]])], MULRAN_THRESHOLDS)
    assert ts.non_negatives[0].tolist() == [0, 1, 2]  # 25 m is a negative at 20 m, not at 50 m


def test_environment_without_positives_is_an_error():
    with pytest.raises(ClprError, match="no scan has a positive within 10.0 m"):
        build_training_set("e", [_run("a", [[0, 0], [100, 0]])], OXFORD_THRESHOLDS)


def test_eval_only_thresholds_refuse_training():
    with pytest.raises(ClprError, match="no training thresholds"):
        build_training_set("e", [_run("a", [[0, 0], [1, 0]])], Thresholds(None, None, 3.0, 30))


def test_multi_session_matches_every_ordered_pair():
    es = build_eval_set(
        "e",
        "multi_session",
        [_run("a", [[0, 0], [100, 0]]), _run("b", [[20, 0], [300, 0]])],
        OXFORD_THRESHOLDS,
    )
    assert set(es.matches) == {(0, 1), (1, 0)}
    assert es.matches[(0, 1)][0].tolist() == [0]  # 20 m < 25 m
    assert es.matches[(0, 1)][1].tolist() == []
    assert es.matches[(1, 0)][0].tolist() == [0] and es.num_queries() == 2
