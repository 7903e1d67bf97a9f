"""Seeds in a sweep's tables (pure): mean ± std per cell and paired differences to a reference.

Cells of one seed share step 1, so seeds pair naturally: the difference of a row to the
reference row is taken seed by seed, and its mean, standard deviation and the number of seeds
agreeing on its sign say whether an ordering holds or is within noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Spread:
    mean: float
    std: float  # sample standard deviation (ddof 1); NaN with one value
    n: int

    def text(self, digits: int = 2) -> str:
        if not math.isfinite(self.mean):
            return "–"
        if self.n < 2:
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}"


def spread(values) -> Spread:
    finite = [float(v) for v in values if math.isfinite(v)]
    if not finite:
        return Spread(float("nan"), float("nan"), 0)
    std = float(np.std(finite, ddof=1)) if len(finite) > 1 else float("nan")
    return Spread(float(np.mean(finite)), std, len(finite))


@dataclass(frozen=True)
class Paired:
    """Per-seed differences row − reference over the seeds both have."""

    difference: Spread
    agree: int  # seeds whose difference has the sign of the mean difference
    seeds: tuple[int, ...]

    def text(self, digits: int = 2) -> str:
        if not self.seeds:
            return "–"
        sign = "+" if self.difference.mean >= 0 else ""
        base = f"{sign}{self.difference.text(digits)}"
        return f"{base} ({self.agree}/{len(self.seeds)})"


def paired(row: dict[int, float], reference: dict[int, float]) -> Paired:
    """``row`` and ``reference``: seed -> value. Seeds missing on either side are left out."""
    seeds = tuple(
        s
        for s in sorted(set(row) & set(reference))
        if math.isfinite(row[s]) and math.isfinite(reference[s])
    )
    diffs = [row[s] - reference[s] for s in seeds]
    d = spread(diffs)
    if not seeds:
        return Paired(d, 0, ())
    sign = np.sign(d.mean)
    agree = sum(1 for x in diffs if np.sign(x) == sign) if sign != 0 else 0
    return Paired(d, agree, seeds)


def estimate_left_s(
    finished_s: dict[bool, list[float]], left: list[bool], spent_s: list[float] | None = None
) -> float | None:
    """Seconds the cells left will take, from the measured times of finished cells of the same
    kind (``True``: a cell that trains its own step 1, ``False``: one that starts from a shared
    one); a kind with no finished cell borrows the other kind's mean. ``spent_s``: what each of
    ``left`` has trained already (a running or interrupted cell), taken off its share, never
    below 0. None: nothing measured."""
    means = {k: float(np.mean(v)) for k, v in finished_s.items() if v}
    if not means:
        return None
    fallback = float(np.mean(list(means.values())))
    spent_s = spent_s or [0.0] * len(left)
    return float(
        sum(max(0.0, means.get(kind, fallback) - spent) for kind, spent in zip(left, spent_s))
    )


def format_duration(seconds: float | None) -> str:
    if seconds is None:
        return "unknown"
    minutes = int(round(seconds / 60))
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


def mean_matrix_run(runs: list, label: str):
    """One ``RunSummary`` whose recall matrices are the element-wise means over ``runs`` (the
    seeds of one table cell), for the heat-maps; seed -1. Its mR@1 equals the mean of the
    seeds' (mR@1 is linear in the last row); its F is the mean matrix's (F takes a maximum)."""
    import dataclasses
    import warnings

    first = runs[0]
    shapes = {r.recall_at_1.shape for r in runs}
    if len(shapes) != 1 or any(r.environments != first.environments for r in runs):
        raise ValueError(f"{label}: the seeds' recall matrices differ in shape or environments")
    with warnings.catch_warnings():  # an all-NaN entry (not evaluated) stays NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        recall = np.nanmean(np.stack([r.recall_at_1 for r in runs]), axis=0)
        pct = np.nanmean(np.stack([r.recall_at_1pct for r in runs]), axis=0)
    return dataclasses.replace(
        first, label=label, seed=-1, recall_at_1=recall, recall_at_1pct=pct, path=first.path
    )
