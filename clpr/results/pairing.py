"""Which records a claim may set side by side, seed by seed (pure).

The same seed gives other numbers on another CPU model, with other kernels or in another
precision, and a cell continued from other step-1 weights is another experiment: a claim's
seed pairs two cells only when every trained step of both ran on one machine (``machine_of``:
CPU model, flags, kernels, precision) and, where both continue a step 1 of one definition,
from the same weights. Other pairs are listed, never counted.
"""

from __future__ import annotations

from clpr.results.machines import machine_of
from clpr.results.record import ResultRecord

OTHER_MACHINE = "other machine"
OTHER_STEP_ONE = "other step 1"


def pair_problem(a: ResultRecord, b: ResultRecord, precision: bool = True) -> str | None:
    """Why ``a`` and ``b`` do not pair (None when they do); ``precision=False`` sets cells of
    two precisions side by side (rows that set them, on one CPU: a measurement of precision)."""
    if machine_of(a, precision) != machine_of(b, precision):
        return OTHER_MACHINE
    if a.pairing_key == b.pairing_key and a.step_one["sha256"] != b.step_one["sha256"]:
        return OTHER_STEP_ONE
    return None
