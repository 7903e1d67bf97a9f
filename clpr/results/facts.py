"""Numbers in the hand-written prose of a results page, computed from the records (pure).

A number that comes from the records carries its source right after it, in an HTML comment
that the rendered page does not show::

    KDF ends at 82.95<!--= regime-voxel-coarse-synth: mR@1[KDF, voxel 0.04] --> mR@1

``clpr results --docs`` rewrites each such number from the records, with the decimals it is
written with; ``--check`` fails when one differs from its source, or when the source names no
sweep, row, environment, step or seed. A page whose first line is ``STRICT`` also fails the check
for every decimal number of its prose without a source.
Numbers in code spans, tables, headings and the generated block are not prose. A paragraph that
quotes numbers of other origins (benchmarks, the paper) begins with ``<!--numbers: cited-->``
and is left alone.

A source is ``SWEEP: TERM [(+|-) TERM]``, optionally ``, seed N``; a term is
``[FACTOR *] METRIC[ROW; ARG; ...]``, its value the mean over the row's recorded seeds (or the
one seed). Metrics:

* ``mR@1[ROW]``, ``F[ROW]``: mean final Recall@1 and forgetting over the trained environments;
* ``R@1[ROW; ENV; step N]``: Recall@1 on ENV after step N (default: the last);
* ``step1[ROW]``: step 1's Recall@1 on its own environments;
* ``final[ROW; step N]``, ``gain[ROW; step N]``: a step's own-environment Recall@1 at its last
  curve point and its gain over its last third (``clpr.results.plateau``);
* ``minutes[ROW; step 1 | later | eval]``: training minutes of step 1 or of the later steps,
  evaluation minutes (a shared step 1 counted at what it took).
"""

from __future__ import annotations

import math
import re
import statistics
from dataclasses import dataclass

from clpr.errors import ClprError
from clpr.results import cost
from clpr.results.plateau import trends
from clpr.results.record import ResultRecord
from clpr.results.summary import summary_of

NUMBER = r"[−+-]?\d+(?:\.\d+)?"
FACT = re.compile(rf"(?P<value>{NUMBER})<!--=\s*(?P<source>.*?)\s*-->")
CITED = "<!--numbers: cited-->"
STRICT = "<!--facts: every decimal number of the prose has a source-->"
_TERM = re.compile(
    r"^\s*(?:(?P<factor>\d+(?:\.\d+)?)\s*\*\s*)?(?P<metric>mR@1|F|R@1|step1|final|gain|minutes)"
    r"\[(?P<args>[^\]]+)\]\s*$"
)
_DECIMAL = re.compile(r"(?<![\w.])[−+-]?\d+\.\d+(?![\w.])")


@dataclass(frozen=True)
class Fact:
    sweep: str
    terms: tuple[tuple[float, str, tuple[str, ...]], ...]  # (sign * factor, metric, args)
    seed: int | None

    @staticmethod
    def parse(source: str) -> "Fact":
        if ":" not in source:
            raise ClprError(f"fact '{source}': write 'SWEEP: METRIC[ROW]'")
        sweep, expr = (part.strip() for part in source.split(":", 1))
        seed = None
        if (m := re.search(r",\s*seed\s+(\d+)\s*$", expr)) is not None:
            seed, expr = int(m.group(1)), expr[: m.start()]
        terms = []
        for sign, text in _split_terms(expr):
            m = _TERM.match(text)
            if m is None:
                raise ClprError(f"fact '{source}': '{text.strip()}' is not METRIC[ROW; ...]")
            factor = sign * float(m.group("factor") or 1.0)
            args = tuple(a.strip() for a in m.group("args").split(";"))
            terms.append((factor, m.group("metric"), args))
        return Fact(sweep, tuple(terms), seed)


def _split_terms(expr: str) -> list[tuple[int, str]]:
    """Top-level ``+`` / ``-`` (outside brackets) separate terms."""
    out, depth, start, sign = [], 0, 0, 1
    for i, ch in enumerate(expr):
        depth += ch == "["
        depth -= ch == "]"
        if depth == 0 and ch in "+-" and expr[start:i].strip():
            out.append((sign, expr[start:i]))
            sign, start = (1 if ch == "+" else -1), i + 1
    out.append((sign, expr[start:]))
    return out


def _step(args: tuple[str, ...], default: int) -> int:
    for a in args:
        if (m := re.fullmatch(r"step\s+(\d+)", a)) is not None:
            return int(m.group(1))
    return default


def _metric(metric: str, args: tuple[str, ...], record: ResultRecord, trainers: dict) -> float:
    p = record.produced
    if metric in ("mR@1", "F"):
        summary = summary_of(record)
        return summary.mean_recall if metric == "mR@1" else summary.forgetting
    if metric == "step1":
        return cost.step_one_recall(record)
    if metric == "R@1":
        if len(args) < 2 or args[1] not in p["environments"]:
            raise ClprError(f"R@1[{'; '.join(args)}]: name an environment of {p['environments']}")
        value = p["recall_at_1"][_step(args, len(p["steps"])) - 1][p["environments"].index(args[1])]
        return math.nan if value is None else float(value)
    if metric in ("final", "gain"):
        found = {t.step: t for t in trends(p.get("learning_curve") or {})}
        step = _step(args, max(found, default=1))
        if step not in found:
            raise ClprError(f"{metric}[{'; '.join(args)}]: no learning curve of step {step}")
        return getattr(found[step], metric)
    which = args[1] if len(args) > 1 else ""
    if which == "step 1":
        return cost._step_one_minutes(record, trainers)
    if which == "later":
        return cost._later_minutes(record)
    if which == "eval":
        return cost._minutes([s.get("eval_s") for s in record.steps])
    raise ClprError(f"minutes[{'; '.join(args)}]: say 'step 1', 'later' or 'eval'")


def evaluate(fact: Fact, records: dict[str, list[ResultRecord]]) -> float:
    """The fact's value from ``records`` ({sweep name: its records})."""
    if fact.sweep not in records:
        raise ClprError(f"fact of sweep '{fact.sweep}': no such sweep in the ledger")
    mine = records[fact.sweep]
    trainers = {r.step_one["sha256"]: r for r in mine if r.step_one.get("trained_here")}
    total = 0.0
    for factor, metric, args in fact.terms:
        rows = [r for r in mine if r.cell.row == args[0]]
        if fact.seed is not None:
            rows = [r for r in rows if r.cell.seed == fact.seed]
        if not rows:
            seeds = "" if fact.seed is None else f", seed {fact.seed}"
            raise ClprError(f"fact of sweep '{fact.sweep}': no record of row '{args[0]}'{seeds}")
        values = [_metric(metric, args, r, trainers) for r in rows]
        known = [v for v in values if math.isfinite(v)]
        if not known:
            raise ClprError(f"fact {metric}[{'; '.join(args)}] of '{fact.sweep}': not recorded")
        total += factor * statistics.fmean(known)
    return total


def _decimals(written: str) -> int:
    return len(written.split(".")[1]) if "." in written else 0


def formatted(value: float, written: str) -> str:
    """``value`` as ``written`` writes numbers: its decimals, its sign and minus character."""
    text = f"{abs(value):.{_decimals(written)}f}"
    negative = value < 0 and float(text) != 0
    if negative:
        return ("−" if "−" in written else "-") + text
    return ("+" + text) if written.startswith("+") else text


def _prose_lines(text: str):
    """(line number, line) of the prose: not code, tables, headings, generated blocks or cited
    paragraphs."""
    fenced = cited = generated = False
    for number, line in enumerate(text.splitlines(), start=1):
        if line.startswith(("<!-- generated by", "<!-- end of")):  # a generated block
            generated = line.startswith("<!-- generated by")
            continue
        if generated:
            continue
        if line.startswith("```"):
            fenced = not fenced
            continue
        if not line.strip():
            cited = False
            continue
        if line.startswith(CITED):
            cited = True
        if fenced or cited or line.startswith(("|", "#", "<!--")):
            continue
        yield number, line


def _sourced(line: str, number: int, records, problems: list[str]) -> str:
    """``line`` with each sourced number rewritten; a number that differed is a problem."""

    def replace(m: re.Match) -> str:
        value = evaluate(Fact.parse(m.group("source")), records)
        new = formatted(value, m.group("value"))
        if new.replace("−", "-") != m.group("value").replace("−", "-"):
            problems.append(
                f"line {number}: {m.group('value')} is {new} in the records ({m.group('source')})"
            )
        return f"{new}<!--= {m.group('source')} -->"

    return FACT.sub(replace, line)


def render_facts(
    text: str, records: dict[str, list[ResultRecord]], strict: bool = True, first_line: int = 1
) -> tuple[str, list[str]]:
    """(``text`` with every sourced number rewritten, problems: one line each for a number that
    differed and, ``strict``, for a decimal number of the prose without a source)."""
    problems, out = [], []
    prose = {n + first_line - 1 for n, _ in _prose_lines(text)}
    for number, line in enumerate(text.splitlines(keepends=True), start=first_line):
        if number in prose:
            line = _sourced(line, number, records, problems)
            if strict:
                bare = _DECIMAL.findall(re.sub(r"`[^`]*`", "", FACT.sub("", line)))
                problems += [f"line {number}: {n} has no source (<!--= SWEEP: METRIC[ROW] -->)"
                             for n in bare]  # fmt: skip
        out.append(line)
    return "".join(out), problems
