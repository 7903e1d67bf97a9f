"""How many distinct queries an evaluation set scores (pure): the denominator that decides how
far one query moves its Recall@1.

multi_session: every scan of a run with a true match in at least one other run (it is a query
of each pair it has a match in; counted once); single_session: every revisit scan (a scan of
its sequence at least the time window older lies within the radius), as ``revisit_recall``
counts them.
"""

from __future__ import annotations

import numpy as np

from clpr.data.records import EvalSet
from clpr.eval.retrieval import revisit_flags


def distinct_queries(eval_set: EvalSet) -> int:
    if eval_set.style == "multi_session":
        found: dict[int, np.ndarray] = {}
        for (q, d), truth in eval_set.matches.items():
            if q != d:
                hit = truth.counts() > 0
                found[q] = found[q] | hit if q in found else hit
        return int(sum(int(v.sum()) for v in found.values()))
    th = eval_set.thresholds
    return int(sum(
        revisit_flags(r.positions, r.timestamps / 1e6, th.test_m, th.time_window_s,
                      th.test_inclusive).sum()
        for r in eval_set.runs
    ))  # fmt: skip
