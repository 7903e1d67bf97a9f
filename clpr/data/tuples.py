"""Pure builders of training tuples and evaluation sets from scan positions (no file I/O)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from clpr.data.layout import EvalStyle, Thresholds
from clpr.data.pointnetvlad import RunScans
from clpr.data.records import EvalRun, EvalSet, Neighbours, TrainingSet
from clpr.errors import ClprError


def _within(tree_points: np.ndarray, query_points: np.ndarray, radius: float) -> list:
    # Strictly "closer than": a scan exactly at the radius is not a neighbour, as with
    # sklearn's query_radius in the PointNetVLAD scripts (measure-zero in practice).
    tree = cKDTree(tree_points)
    return tree.query_ball_point(query_points, r=np.nextafter(radius, 0.0))


def build_training_set(env: str, runs: list[RunScans], thresholds: Thresholds) -> TrainingSet:
    """Positives within the positive radius (self excluded), non-negatives within the negative
    radius (self included), over all training runs pooled together."""
    if thresholds.train_positive_m is None or thresholds.train_negative_m is None:
        raise ClprError(f"environment '{env}' has no training thresholds (evaluation only)")
    if not runs or sum(len(r.rel_paths) for r in runs) == 0:
        raise ClprError(f"environment '{env}': no training scans")
    positions = np.concatenate([r.positions for r in runs])
    positives = [
        [j for j in row if j != i]
        for i, row in enumerate(_within(positions, positions, thresholds.train_positive_m))
    ]
    non_negatives = _within(positions, positions, thresholds.train_negative_m)
    if not any(positives):
        raise ClprError(
            f"environment '{env}': no scan has a positive within "
            f"{thresholds.train_positive_m} m; check positions/thresholds"
        )
    run_index = np.concatenate([np.full(len(r.rel_paths), k) for k, r in enumerate(runs)])
    return TrainingSet(
        env=env,
        thresholds=thresholds,
        rel_paths=[p for r in runs for p in r.rel_paths],
        timestamps=np.concatenate([r.timestamps for r in runs]),
        positions=positions,
        positives=Neighbours.from_lists(positives),
        non_negatives=Neighbours.from_lists(non_negatives),
        runs=run_index.astype(np.int64),
        run_names=[r.run for r in runs],
    )


def build_eval_set(
    env: str,
    style: EvalStyle,
    runs: list[RunScans],
    thresholds: Thresholds,
    queries: list[np.ndarray] | None = None,
) -> EvalSet:
    """Database/query true matches for every ordered pair of runs (multi-session), or the bare
    chronological runs (single-session revisits are derived at evaluation time).

    ``queries[k]`` (multi-session only) marks the scans of run k that are queries; the others stay
    in the database but get no match list, so they are never evaluated (Oxford: only scans inside
    the test regions are queries)."""
    eval_runs = [EvalRun(r.run, r.rel_paths, r.timestamps, r.positions) for r in runs]
    if any(len(r) == 0 for r in eval_runs):
        empty = next(r.name for r in eval_runs if len(r) == 0)
        raise ClprError(f"environment '{env}': test run '{empty}' has no scans")
    matches: dict[tuple[int, int], Neighbours] = {}
    if queries is not None and style != "multi_session":
        raise ValueError("query masks apply to multi-session evaluation only")
    if queries is not None and not any(np.any(m) for m in queries):
        raise ClprError(f"environment '{env}': no test scan lies inside the test regions")
    if style == "multi_session":
        if len(runs) < 2:
            raise ClprError(f"environment '{env}': multi-session evaluation needs >= 2 test runs")
        for q, query in enumerate(eval_runs):
            for d, db in enumerate(eval_runs):
                if q != d:
                    found = _within(db.positions, query.positions, thresholds.test_m)
                    if queries is not None:
                        found = [f if keep else [] for f, keep in zip(found, queries[q])]
                    matches[(q, d)] = Neighbours.from_lists(found)
    return EvalSet(env, style, thresholds, eval_runs, matches)
