"""The same cell measured on different machines (pure): how far a number moves when only the
CPU or torch's kernels change, beside the seed spread that is the yardstick for it.

Records with one ``definition_sha256`` that continued from the same step-1 weights are one
experiment; where the ledger holds such an experiment from more than one machine (CPU model,
its kernel flags, the kernels torch used), the table shows each measurement, its difference to
the first (the machine with the most records), and the standard deviation over seeds of that
row on the first machine.
"""

from __future__ import annotations

import io
import math
import statistics

from clpr.results.record import ResultRecord
from clpr.results.summary import summary_of


def machine_of(record: ResultRecord, precision: bool = True) -> str:
    """What the record's trained steps ran on, e.g. ``AMD EPYC [avx2 fma], DEFAULT kernels``
    (``, bf16`` where the backbone computed in bf16, unless ``precision`` is False)."""
    names = []
    for step in record.steps:
        if not step.get("cpu"):
            continue
        flags = " ".join(step.get("cpu_flags") or [])
        name = f"{step['cpu']} [{flags}]" if flags else step["cpu"]
        kernels = step.get("kernels")
        name += f", {kernels} kernels" if kernels else ", kernels unrecorded"
        if precision and step.get("precision") == "bf16":  # precision: auto resolves per machine
            name += ", bf16"
        if name not in names:
            names.append(name)
    return "; ".join(names) or "unrecorded machine"


def _metrics(record: ResultRecord) -> tuple[float, float]:

    summary = summary_of(record)
    return summary.mean_recall, summary.forgetting


def _seed_spread(record: ResultRecord, machine: str, named: list[tuple[str, ResultRecord]]) -> str:
    """Std over seeds of ``record``'s row on ``machine`` (mR@1 / F), '–' with fewer than 2;
    ``named``: (machine, record) of the ledger."""
    same = {}
    for name, r in named:
        if r.row_sha256 == record.row_sha256 and name == machine:
            same.setdefault(r.cell.seed, _metrics(r))
    if len(same) < 2:
        return "–"
    recall = statistics.stdev(v[0] for v in same.values())
    forgetting = statistics.stdev(v[1] for v in same.values())
    return f"{recall:.2f} / {forgetting:.2f} ({len(same)} seeds)"


def across_machines(records: list[ResultRecord]) -> str:
    """Markdown: every definition recorded on more than one machine ('' when none is)."""
    named = [(machine_of(r), r) for r in records]
    groups: dict[str, list[tuple[str, ResultRecord]]] = {}
    measured: dict[str, int] = {}  # records per machine: the one with most comes first
    for name, r in named:
        # one experiment: one definition continued from the same step-1 weights
        groups.setdefault((r.definition_sha256, r.step_one.get("sha256")), []).append((name, r))
        measured[name] = measured.get(name, 0) + 1
    rows = []
    for group in groups.values():
        machines: dict[str, ResultRecord] = {}
        for name, r in sorted(group, key=lambda x: (-measured[x[0]], x[0])):
            machines.setdefault(name, r)
        if len(machines) < 2:
            continue
        first_machine, first = next(iter(machines.items()))
        base = _metrics(first)
        for machine, r in machines.items():
            recall, forgetting = _metrics(r)
            diff = "–" if r is first else _difference(recall - base[0], forgetting - base[1])
            spread = _seed_spread(first, first_machine, named) if r is first else ""
            rows.append(
                f"| {r.cell.sweep} / {r.cell.row} / seed {r.cell.seed} | {machine} | "
                f"{recall:.2f} / {forgetting:.2f} | {diff} | {spread} |"
            )
    if not rows:
        return ""
    buf = io.StringIO()
    buf.write("### The same cell on other machines\n\n")
    buf.write("| cell | machine | mR@1 / F | difference to the first | seed std of the row |\n")
    buf.write("|---|---|---|---|---|\n")
    buf.write("\n".join(rows) + "\n\n")
    buf.write(
        "one definition (config, protocol, data, seed) continued from the same step-1 weights "
        "and measured on several machines; the seed "
        "std is the row's over its seeds on the first machine\n"
    )
    return buf.getvalue()


def _difference(recall: float, forgetting: float) -> str:
    if not (math.isfinite(recall) and math.isfinite(forgetting)):
        return "–"
    return f"{recall:+.2f} / {forgetting:+.2f}"
