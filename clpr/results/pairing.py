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


def pair_problem(a: ResultRecord, b: ResultRecord) -> str | None:
    """Why ``a`` and ``b`` do not pair (None when they do)."""
    if machine_of(a) != machine_of(b):
        return OTHER_MACHINE
    same_definition = (a.definition.get("step_one_sha256"), a.step_one.get("place_kind")) == (
        b.definition.get("step_one_sha256"), b.step_one.get("place_kind"))  # fmt: skip
    if same_definition and a.step_one.get("sha256") != b.step_one.get("sha256"):
        return OTHER_STEP_ONE
    return None


def refusal(a: ResultRecord, where_a: str, b: ResultRecord, where_b: str) -> str | None:
    """One line naming both records and their machines when they do not pair."""
    problem = pair_problem(a, b)
    if problem is None:
        return None
    if problem == OTHER_MACHINE:
        return (f"{where_a} ({machine_of(a)}) does not pair with {where_b} ({machine_of(b)}): "
                f"cells of a claim must run on one machine")  # fmt: skip
    return (f"{where_a} continued from step-1 weights {a.step_one['sha256'][:12]}, {where_b} "
            f"from {b.step_one['sha256'][:12]}: they do not pair")  # fmt: skip
