"""A result record's recall matrices as a ``RunSummary`` (the report's type), the one place
every results table reads them from."""

from __future__ import annotations

import numpy as np

from clpr.report.summary import RunSummary
from clpr.results.record import ResultRecord


def summary_of(record: ResultRecord, where: str = "") -> RunSummary:
    p = record.produced

    def matrix(rows):
        return np.array([[np.nan if v is None else v for v in r] for r in rows], dtype=float)

    r1 = matrix(p["recall_at_1"])
    pct = matrix(p["recall_at_1pct"]) if p.get("recall_at_1pct") else np.full(r1.shape, np.nan)
    return RunSummary(
        path=where or record.cell.row,
        label=record.cell.row,
        method=record.definition["method"]["name"],
        backbone=record.cell.backbone,
        seed=record.cell.seed,
        environments=list(p["environments"]),
        trained=list(p["trained"]),
        steps=list(p["steps"]),
        recall_at_1=r1,
        recall_at_1pct=pct,
        total_steps=len(p["steps"]),
    )
