"""What a cell costs and what its step 1 reached, per row (pure: records in, a table out).

For each row and backbone, means over the recorded seeds of: step 1's Recall@1 on its own
environments, mR@1 / F, and the minutes of training (step 1 and the later steps apart) and of
evaluation. A cell that started from a shared step 1 did not pay for it: its step-1 minutes
are those of the record of the same sweep that trained that step 1 (the same weights), so a
row's cost is what the cell would cost alone.
"""

from __future__ import annotations

import csv
import io
import math
import statistics

from clpr.results.machines import machine_of
from clpr.results.record import ResultRecord
from clpr.results.summary import summary_of


def minutes(values: list) -> float:
    known = [v for v in values if v is not None]
    return sum(known) / 60 if known else math.nan


def step_one_recall(record: ResultRecord) -> float:
    """Mean Recall@1 (%) of the environments step 1 trains, after step 1 (the trained ones
    evaluated then: a continual step 1 evaluates only what it has seen)."""
    p = record.produced
    row = p["recall_at_1"][0]
    values = [row[p["environments"].index(env)] for env in p["trained"]]
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else math.nan


def step_one_minutes(record: ResultRecord, trainers: dict[str, ResultRecord]) -> float:
    """Step 1's training minutes: its own, or those of the record that trained its weights."""
    first = [s for s in record.steps if s.get("step") == 1]
    own = minutes([s.get("train_s") for s in first])
    if record.step_one.get("trained_here") or math.isfinite(own):
        return own
    trainer = trainers.get(record.step_one["sha256"])
    return step_one_minutes(trainer, {}) if trainer is not None else math.nan


def later_minutes(record: ResultRecord) -> float:
    return minutes([s.get("train_s") for s in record.steps if s.get("step") != 1])


def _mean(values: list[float]) -> str:
    known = [v for v in values if math.isfinite(v)]
    return f"{statistics.fmean(known):.1f}" if known else "–"


def cost_table(records: list[ResultRecord], order: list[str]) -> tuple[str, str]:
    """Markdown and CSV, one line per (row, backbone) in ``order`` (the sweep's row titles)."""

    trainers = {r.step_one["sha256"]: r for r in records if r.step_one.get("trained_here")}
    rows: dict[tuple[str, str], list[ResultRecord]] = {}
    for r in records:
        rows.setdefault((r.cell.row, r.cell.backbone), []).append(r)
    header = ["method", "backbone", "seeds", "step 1 R@1", "mR@1 / F", "step 1 min",
              "later steps min", "eval min", "machine"]  # fmt: skip
    md = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    for (row, backbone), group in sorted(rows.items(), key=lambda kv: order.index(kv[0][0])):
        summaries = [summary_of(r) for r in group]
        values = [
            str(len(group)),
            _mean([step_one_recall(r) for r in group]),
            f"{_mean([s.mean_recall for s in summaries])} / "
            f"{_mean([s.forgetting for s in summaries])}",
            _mean([step_one_minutes(r, trainers) for r in group]),
            _mean([later_minutes(r) for r in group]),
            _mean([minutes([s.get("eval_s") for s in r.steps]) for r in group]),
            "; ".join(sorted({machine_of(r) for r in group})),
        ]
        md.append("| " + " | ".join([row, backbone, *values]) + " |")
        writer.writerow([row, backbone, *values])
    note = (
        "\ncost per cell: means over the recorded seeds; step 1's Recall@1 on its own "
        "environments after step 1 (%); minutes of training and evaluation, a shared step 1 "
        "counted at what its training took; a row that took every step of its twin (fusion) "
        "trained no later step (–)\n"
    )
    return "\n".join(md) + "\n" + note, buf.getvalue()
