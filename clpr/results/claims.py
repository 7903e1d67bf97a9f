"""Claims a sweep file states about its rows, evaluated seed by seed (pure).

    F[KDF] <= 0.17 * F[Fine-tuning]
    mR@1[KDF] >= mR@1[Joint training] - 3

A side is ``[factor *] metric[row] [+|- constant]``; metrics are ``mR@1`` and ``F`` (over the
trained environments, %), rows are the sweep's row titles. Per seed the claim holds or not;
the verdict is *holds* when it holds on every seed, *does not hold* when it fails on every
seed, and *within noise* when the seeds disagree. Only seeds whose two cells pair count
(``clpr.results.pairing``: one machine, one step 1); the others are listed. A claim resting
on a cell with a step that had not levelled off reads *not levelled*, never a verdict.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from clpr.errors import ClprError

METRICS = ("mR@1", "F")
_SIDE = re.compile(
    r"^\s*(?:(?P<factor>[-+]?\d+(?:\.\d+)?)\s*\*\s*)?(?P<metric>mR@1|F)\[(?P<row>[^\]]+)\]"
    r"\s*(?:(?P<sign>[-+])\s*(?P<constant>\d+(?:\.\d+)?))?\s*$"
)
_OPS = {"<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b, "<": lambda a, b: a < b,
        ">": lambda a, b: a > b}  # fmt: skip


@dataclass(frozen=True)
class Side:
    metric: str
    row: str
    factor: float = 1.0
    constant: float = 0.0

    def value(self, values: dict[str, dict[str, float]]) -> float:
        return self.factor * values[self.row][self.metric] + self.constant


@dataclass(frozen=True)
class Claim:
    text: str
    left: Side
    op: str
    right: Side


@dataclass(frozen=True)
class Verdict:
    claim: Claim
    held: tuple[int, ...]  # seeds on which it holds
    seeds: tuple[int, ...]
    margin: float  # mean over seeds of left - right
    excluded: tuple[tuple[int, str], ...] = ()  # (seed, why its cells do not pair)
    levelling: str = "unmeasured"  # yes | no | unmeasured, over the counted cells
    rising: str = ""  # which counted cells had a step still rising

    @property
    def outcome(self) -> str:
        if self.levelling == "no":
            return "not levelled"
        if not self.seeds:
            return "no paired seeds" if self.excluded else "no finished seeds"
        if len(self.held) == len(self.seeds):
            return "holds"
        if not self.held:
            return "does not hold"
        return "within noise"

    def text(self) -> str:
        out = f"{self.outcome} ({len(self.held)}/{len(self.seeds)} seeds)"
        if self.rising:
            out += f": {self.rising}"
        if self.excluded:
            out += "; " + ", ".join(f"seed {seed} {why}" for seed, why in self.excluded)
        return out


def parse_claim(text: str) -> Claim:
    for op in ("<=", ">=", "<", ">"):
        if op in text:
            left, right = text.split(op, 1)
            return Claim(text, _side(left, text), op, _side(right, text))
    raise ClprError(f"claim '{text}': no comparison (<=, >=, <, >)")


def _side(part: str, text: str) -> Side:
    match = _SIDE.match(part)
    if match is None:
        raise ClprError(
            f"claim '{text}': '{part.strip()}' is not [factor *] metric[row] [+|- constant] "
            f"with a metric of {', '.join(METRICS)}"
        )
    constant = float(match["constant"] or 0.0) * (-1 if match["sign"] == "-" else 1)
    return Side(match["metric"], match["row"].strip(), float(match["factor"] or 1.0), constant)


def evaluate(
    claim: Claim,
    per_seed: dict[str, dict[int, dict[str, float]]],
    excluded: tuple[tuple[int, str], ...] = (),
    levelling: tuple[str, str] = ("unmeasured", ""),
) -> Verdict:
    """``per_seed[row][seed] = {"mR@1": ..., "F": ...}`` for every row of the sweep (whose file
    was refused if a claim names no row: ``SweepSpec``); seeds both rows have. ``excluded``:
    the seeds left out because their cells do not pair; ``levelling``: (state, which cells
    rose) of the counted cells (``clpr.results.plateau.levelling``)."""
    seeds = tuple(sorted(set(per_seed[claim.left.row]) & set(per_seed[claim.right.row])))
    held, margins = [], []
    for seed in seeds:
        values = {row: per_seed[row][seed] for row in (claim.left.row, claim.right.row)}
        a, b = claim.left.value(values), claim.right.value(values)
        margins.append(a - b)
        if _OPS[claim.op](a, b):
            held.append(seed)
    margin = sum(margins) / len(margins) if margins else float("nan")
    return Verdict(claim, tuple(held), seeds, margin, excluded, *levelling)
