"""Per-epoch CSV logs of a run (``scalars.csv``, ``learning_curve.csv``): rows that begin with
(1-based step, epoch). A resumed run keeps the rows of the epochs its checkpoint includes and
trains the later ones again, so no epoch appears twice."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Callable

from clpr.io.atomic import write_text


def keep_epochs(path: Path, keep: Callable[[int, int], bool]) -> list[str] | None:
    """Rewrite ``path`` (atomically) with its header and the rows ``keep(step, epoch)`` accepts;
    the header, or None when there is no file or it is empty."""
    if not path.is_file():
        return None
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    if not rows:
        return None
    kept = [r for r in rows[1:] if keep(int(r[0]), int(r[1]))]
    buf = io.StringIO()
    csv.writer(buf).writerows([rows[0], *kept])
    write_text(path, buf.getvalue())
    return rows[0]
