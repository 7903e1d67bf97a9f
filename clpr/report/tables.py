"""The results table as pure data (header + rows of numbers), then rendered for the console
(rich), Markdown and CSV. Best value per column: highest recall, lowest forgetting."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from clpr.report.summary import RunSummary


@dataclass
class Table:
    header: list[str]
    rows: list[list]  # first two cells text (method, backbone), then numbers (NaN = none)
    lower_is_better: set[int]  # column indices where the minimum is best

    def best(self) -> set[tuple[int, int]]:
        marks = set()
        for col in range(2, len(self.header)):
            values = [row[col] for row in self.rows]
            finite = [v for v in values if isinstance(v, float) and math.isfinite(v)]
            if len(finite) < 2:
                continue
            target = min(finite) if col in self.lower_is_better else max(finite)
            marks |= {(r, col) for r, v in enumerate(values) if v == target}
        return marks


def _environments(runs: list[RunSummary]) -> list[str]:
    names: list[str] = []
    for run in runs:
        names += [e for e in run.environments if e not in names]
    return names


def _final(run: RunSummary, matrix: np.ndarray, env: str) -> float:
    if env not in run.environments:
        return float("nan")
    return float(matrix[-1, run.environments.index(env)])


def results_table(runs: list[RunSummary]) -> Table:
    envs = _environments(runs)
    with_pct = [e for e in envs if any(np.isfinite(_final(r, r.recall_at_1pct, e)) for r in runs)]
    header = ["method", "backbone"] + [f"{e} R@1" for e in envs]
    header += [f"{e} R@1%" for e in with_pct] + ["mR@1", "F"]
    rows = []
    for run in runs:
        row = [run.label, run.backbone]
        row += [_final(run, run.recall_at_1, e) for e in envs]
        row += [_final(run, run.recall_at_1pct, e) for e in with_pct]
        row += [run.mean_recall, run.forgetting]
        rows.append(row)
    return Table(header, rows, {len(header) - 1})


def _cell(value, digits: int = 1) -> str:
    if isinstance(value, str):
        return value
    return "–" if not math.isfinite(value) else f"{value:.{digits}f}"


def to_markdown(table: Table) -> str:
    best = table.best()
    lines = ["| " + " | ".join(table.header) + " |", "|" + "---|" * len(table.header)]
    for r, row in enumerate(table.rows):
        cells = [f"**{_cell(v)}**" if (r, c) in best else _cell(v) for c, v in enumerate(row)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def to_csv(table: Table) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(table.header)
    for row in table.rows:
        writer.writerow(
            [
                v if isinstance(v, str) else ("" if not math.isfinite(v) else round(v, 4))
                for v in row
            ]
        )
    return buf.getvalue()


def to_rich(table: Table, title: str = "results"):
    from rich.table import Table as RichTable

    best = table.best()
    out = RichTable(title=title)
    for c, name in enumerate(table.header):
        out.add_column(name, justify="left" if c < 2 else "right")
    for r, row in enumerate(table.rows):
        out.add_row(
            *[
                f"[bold green]{_cell(v)}[/]" if (r, c) in best else _cell(v)
                for c, v in enumerate(row)
            ]
        )
    return out


def matrix_markdown(run: RunSummary) -> str:
    """One run's recall matrix (rows = steps) as Markdown."""
    lines = [
        "| step | " + " | ".join(run.environments) + " |",
        "|" + "---|" * (len(run.environments) + 1),
    ]
    for name, row in zip(run.steps, run.recall_at_1):
        lines.append(f"| {name} | " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines) + "\n"
