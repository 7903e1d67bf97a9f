"""Continual-learning metrics from a recall matrix, as pure functions.

``R[t, k]`` is the Recall@1 (%) of environment k after training step t (rows = steps, columns =
environments), NaN where k has not been introduced yet. The step at which k is introduced is the
first row where ``R[:, k]`` is not NaN.
"""

from __future__ import annotations

import numpy as np


def _matrix(recall: np.ndarray) -> np.ndarray:
    r = np.asarray(recall, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] == 0:
        raise ValueError(f"recall matrix must be (steps, environments), got shape {r.shape}")
    return r


def introduced_at(recall: np.ndarray) -> np.ndarray:
    """First step at which each environment has a value (-1 if never)."""
    r = _matrix(recall)
    seen = ~np.isnan(r)
    return np.where(seen.any(axis=0), seen.argmax(axis=0), -1)


def mean_final_recall(recall: np.ndarray) -> float:
    """mR@1: mean over environments of the recall after the last step."""
    final = _matrix(recall)[-1]
    return float(np.nanmean(final))


def forgetting_per_env(recall: np.ndarray, legacy: bool = False) -> np.ndarray:
    """F_k = max over steps from k's introduction to T-1 of R[t, k], minus R[T, k].

    NaN for environments introduced at the last step (nothing to forget yet).
    ``legacy=True`` reproduces InCloud's ``IncrementalTracker``, whose max skips the step right
    after k's introduction: max(R[s], R[s+2], ..., R[T]) - R[T] (anchors.md section 3).
    """
    r = _matrix(recall)
    last = r.shape[0] - 1
    out = np.full(r.shape[1], np.nan)
    for k, s in enumerate(introduced_at(r)):
        if s < 0 or s >= last:
            continue
        history = r[s:last, k] if not legacy else _legacy_history(r[s:, k])
        out[k] = np.nanmax(history) - r[last, k]
    return out


def _legacy_history(values: np.ndarray) -> np.ndarray:
    greatest, most_recent = np.nan, np.nan
    for v in values:  # a literal replay of InCloud's update rule
        greatest = most_recent if np.isnan(greatest) else max(greatest, v)
        most_recent = v
    return np.array([greatest])


def forgetting(recall: np.ndarray, legacy: bool = False) -> float:
    """F: mean of ``forgetting_per_env`` over the environments that have one."""
    per_env = forgetting_per_env(recall, legacy)
    return float(np.nanmean(per_env)) if np.isfinite(per_env).any() else float("nan")


def mean_incremental_recall(recall: np.ndarray) -> float:
    """mIR@1 (LifelongPR): mean over steps of the mean recall over environments seen so far."""
    r = _matrix(recall)
    return float(np.mean([np.nanmean(row) for row in r if np.isfinite(row).any()]))


def summary_metrics(matrix: np.ndarray, envs: list[str], trained: list[str]) -> dict:
    """metrics.json of a recall matrix: mR@1, forgetting (and its legacy form), mean
    incremental Recall@1 over the ``trained`` columns; per-environment forgetting and final
    Recall@1."""
    cols = [envs.index(e) for e in trained]
    sub = np.asarray(matrix, float)[:, cols]
    per_env = forgetting_per_env(sub)
    final = np.asarray(matrix, float)[-1]
    return {
        "mean_recall_at_1": mean_final_recall(sub),
        "forgetting": forgetting(sub),
        "forgetting_legacy": forgetting(sub, legacy=True),
        "mean_incremental_recall_at_1": mean_incremental_recall(sub),
        "forgetting_per_env": {
            e: (None if np.isnan(f) else float(f)) for e, f in zip(trained, per_env)
        },
        "final_recall_at_1": {e: (None if np.isnan(v) else float(v)) for e, v in zip(envs, final)},
    }
