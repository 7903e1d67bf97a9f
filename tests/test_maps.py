"""Retrieval outcomes (correct / wrong / no true match) on hand-made evaluation sets, and the
retrieval maps of the report written from a run's own records."""

import json

import numpy as np
import pytest

from clpr.data.layout import Thresholds
from clpr.data.records import EvalRun, EvalSet, Neighbours
from clpr.eval.outcomes import CORRECT, NO_MATCH, WRONG, environment_outcomes, revisit_outcomes
from clpr.eval.retrieval import pair_recall, revisit_recall


def _run(name, xy):
    xy = np.asarray(xy, float)
    return EvalRun(
        name, [f"{name}/{i}.bin" for i in range(len(xy))], np.arange(len(xy)) * 10**6, xy
    )


def test_multi_session_outcomes_by_hand():
    db = _run("db", [[0, 0], [100, 0], [200, 0]])
    queries = _run("q", [[1, 0], [99, 0], [500, 0]])
    truth = Neighbours.from_lists([np.array([0]), np.array([1]), np.array([], int)])
    back = Neighbours.from_lists([np.array([0]), np.array([1]), np.array([], int)])
    es = EvalSet("e", "multi_session", Thresholds(None, None, 25.0), [db, queries],
                 {(1, 0): truth, (0, 1): back})  # fmt: skip
    # descriptors: query 0 looks like db 0 (correct), query 1 like db 2 (wrong), query 2 no truth
    emb = [np.array([[0.0], [1.0], [2.0]]), np.array([[0.05], [1.9], [1.0]])]
    out = environment_outcomes(es, emb)
    rows = out.query_run == 1
    assert out.outcome[rows].tolist() == [CORRECT, WRONG, NO_MATCH]
    assert out.match[rows].tolist() == [0, 2, 1] and out.truth[rows].tolist() == [0, 1, -1]
    np.testing.assert_allclose(out.descriptor_distance[rows], [0.05, 0.1, 0.0], atol=1e-6)
    assert out.truth_distance[rows][1] == pytest.approx(0.9)
    pair = pair_recall(emb[0], emb[1], truth)
    recall = 100.0 * (out.outcome[rows] == CORRECT).sum() / (out.outcome[rows] != NO_MATCH).sum()
    assert recall == pytest.approx(pair.recall_at_k[0])  # the same numbers as Recall@1


def test_revisit_outcomes_by_hand_and_equal_to_revisit_recall():
    # scans at t = 0, 100, 200, 300 s; window 90 s; radius 10 m
    xy = np.array([[0, 0], [50, 0], [1, 0], [49, 0]], float)
    t = np.array([0.0, 100.0, 200.0, 300.0])
    emb = np.array([[0.0], [5.0], [5.1], [0.2]])  # scan 2 looks like 1 (wrong), 3 like 0 (wrong)
    out = revisit_outcomes(emb, xy, t, 10.0, 90.0)
    assert out.query.tolist() == [1, 2, 3]  # scan 0 has no older candidate
    assert out.outcome.tolist() == [NO_MATCH, WRONG, WRONG]
    assert out.match.tolist() == [0, 1, 0] and out.truth.tolist() == [-1, 0, 1]
    good = revisit_outcomes(np.array([[0.0], [5.0], [0.1], [5.1]]), xy, t, 10.0, 90.0)
    assert good.outcome.tolist() == [NO_MATCH, CORRECT, CORRECT]
    for e in (emb, np.array([[0.0], [5.0], [0.1], [5.1]])):
        expected = revisit_recall(e, xy, t, 10.0, 90.0).recall_at_1
        assert revisit_outcomes(e, xy, t, 10.0, 90.0).recall_at_1() == pytest.approx(expected)


@pytest.fixture(scope="module")
def two_runs(trained_run):
    return [trained_run("method.name=finetune"), trained_run("method.name=kdf")]  # read only


def test_a_run_records_every_query_outcome_consistent_with_its_recall(two_runs):
    from clpr.run import RunFolder

    matrix = json.loads((two_runs[1] / "recall_matrix.json").read_text())
    records = RunFolder(two_runs[1]).retrieval_records()  # after the last step
    assert set(records) == set(matrix["environments"])  # tiny-2step: one set per environment
    for k, env in enumerate(matrix["environments"]):
        o = records[env].outcomes
        if records[env].meta["style"] == "multi_session":  # the mean over (query, db) run pairs
            pairs = sorted(set(zip(o.query_run.tolist(), o.db_run.tolist())))
            per_pair = []
            for q, d in pairs:
                rows = (o.query_run == q) & (o.db_run == d) & (o.outcome != NO_MATCH)
                if rows.any():
                    per_pair.append(100.0 * (o.outcome[rows] == CORRECT).mean())
            recall = float(np.mean(per_pair))
        else:
            recall = o.recall_at_1()
        assert recall == pytest.approx(matrix["recall_at_1"][-1][k], abs=1e-3), env
        assert records[env].meta["recall_at_1"] == pytest.approx(
            matrix["recall_at_1"][-1][k], abs=1e-3
        )
    size = sum(p.stat().st_size for p in (two_runs[1] / "retrieval").rglob("*.npz"))
    assert size < 2_000_000  # cheap enough to keep in every run folder


def test_the_report_shows_maps_side_by_side_and_the_worst_matches(two_runs, tmp_path):
    from clpr.report.runner import write_report

    out = tmp_path / "report"
    write_report(two_runs, out, "maps")
    maps = sorted(p.name for p in out.glob("map-*.png"))
    assert maps == ["map-campus.png", "map-unseen.png", "map-urban.png"]
    assert all((out / m).stat().st_size > 10_000 for m in maps)
    assert list(out.glob("matches-*.png"))  # worst matches of at least one run
    page = (out / "report.html").read_text()
    assert "Where retrieval is right and wrong" in page and page.count("retrieval map") == 3
    write_report(two_runs, out, "maps")  # a report with maps is re-rendered in place
