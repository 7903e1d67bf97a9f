"""The records of a sweep folder's finished run folders (``clpr results runs/sweeps/NAME``),
built as ``clpr sweep`` would record them."""

from __future__ import annotations

from pathlib import Path

from clpr.results.collect import record_of_run
from clpr.results.record import ResultRecord
from clpr.results.spec import SweepSpec
from clpr.sweep.cells import build_cells, state
from clpr.sweep.recorded import ledger_cell


def records_of_runs(spec: SweepSpec, folder: Path) -> list[tuple[str, ResultRecord]]:
    out = []
    for cell in build_cells(spec, folder):
        if state(cell) == "done":
            out.append((str(cell.folder), record_of_run(cell.folder, ledger_cell(spec, cell))))
    return out
