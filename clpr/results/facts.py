"""Numbers in the hand-written prose of a results page, computed from the records (pure).

A number that comes from the records carries its source right after it, in an HTML comment
that the rendered page does not show::

    KDF ends at 82.95<!--= regime-voxel-coarse-synth: mR@1[KDF, voxel 0.04] --> mR@1

``clpr results --docs`` rewrites each such number from the records, with the decimals it is
written with; ``--check`` fails when one differs from its source, or when the source names no
sweep, row, environment, step or seed. A page whose first line is ``STRICT`` also fails the check
for every decimal number of its prose without a source; a ``STRICT`` line further down does so
for its part of the page, up to the next top-level (``# ``) heading.
Numbers in code spans, tables, headings and the generated block are not prose. A paragraph that
quotes numbers of other origins (benchmarks, the paper) begins with ``<!--numbers: cited-->``
and is left alone.

A source is ``SWEEP: TERM [(+|-) TERM]`` or ``SWEEP: sd(TERM [(+|-) TERM])``, optionally
``, seed N``; a term is ``[FACTOR *] METRIC[ROW; ARG; ...]``. The terms are summed seed by seed
over the seeds all their rows have, then averaged (or their sample standard deviation taken:
``sd``, as the tables' ``±``). Metrics:

* ``mR@1[ROW]``, ``F[ROW]``: mean final Recall@1 and forgetting over the trained environments;
* ``R@1[ROW; ENV; step N]``: Recall@1 on ENV after step N (default: the last);
* ``step1[ROW]``: step 1's Recall@1 on its own environments;
* ``final[ROW; step N]``, ``gain[ROW; step N]``: a step's own-environment Recall@1 at its last
  curve point and its gain over its last third (``clpr.results.plateau``);
* ``loss[ROW; TERM; step N]``: a loss term's mean over step N's training (``loss_terms``);
* ``minutes[ROW; step 1 | later | eval]``: training minutes of step 1 or of the later steps,
  evaluation minutes (a shared step 1 counted at what it took).

A fact that names several rows counts a seed only where their records pair, as a claim does
(``clpr.results.pairing``: one CPU and kernels, one step 1; rows may set other precisions); a fact
none of whose seeds pair is refused, naming the first seed and why.
"""

from __future__ import annotations

import math
import re
import statistics
from dataclasses import dataclass

from clpr.errors import ClprError
from clpr.results import cost
from clpr.results.pairing import pair_problem
from clpr.results.plateau import trends
from clpr.results.record import ResultRecord
from clpr.results.summary import summary_of

NUMBER = r"[−+-]?\d+(?:\.\d+)?"
FACT = re.compile(rf"(?P<value>{NUMBER})<!--=\s*(?P<source>.*?)\s*-->")
CITED = "<!--numbers: cited-->"
STRICT = "<!--facts: every decimal number of the prose has a source-->"
_TERM = re.compile(
    r"^\s*(?:(?P<factor>\d+(?:\.\d+)?)\s*\*\s*)?(?P<metric>mR@1|F|R@1|step1|final|gain|loss|minutes)"
    r"\[(?P<args>[^\]]+)\]\s*$"
)
_DECIMAL = re.compile(r"(?<![\w.])[−+-]?\d+\.\d+(?![\w.])")


@dataclass(frozen=True)
class Fact:
    sweep: str
    terms: tuple[tuple[float, str, tuple[str, ...]], ...]  # (sign * factor, metric, args)
    seed: int | None
    statistic: str = "mean"  # over seeds: mean, or sd (sample standard deviation)

    @staticmethod
    def parse(source: str) -> "Fact":
        if ":" not in source:
            raise ClprError(f"fact '{source}': write 'SWEEP: METRIC[ROW]'")
        sweep, expr = (part.strip() for part in source.split(":", 1))
        seed = None
        if (m := re.search(r",\s*seed\s+(\d+)\s*$", expr)) is not None:
            seed, expr = int(m.group(1)), expr[: m.start()]
        statistic = "mean"
        if (m := re.fullmatch(r"\s*sd\((.*)\)\s*", expr)) is not None:
            statistic, expr = "sd", m.group(1)
        terms = []
        for sign, text in _split_terms(expr):
            m = _TERM.match(text)
            if m is None:
                raise ClprError(f"fact '{source}': '{text.strip()}' is not METRIC[ROW; ...]")
            factor = sign * float(m.group("factor") or 1.0)
            args = tuple(a.strip() for a in m.group("args").split(";"))
            terms.append((factor, m.group("metric"), args))
        return Fact(sweep, tuple(terms), seed, statistic)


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
    if metric == "loss":
        return _loss(args, p.get("loss_terms") or {})
    which = args[1] if len(args) > 1 else ""
    if which == "step 1":
        return cost.step_one_minutes(record, trainers)
    if which == "later":
        return cost.later_minutes(record)
    if which == "eval":
        return cost.minutes([s.get("eval_s") for s in record.steps])
    raise ClprError(f"minutes[{'; '.join(args)}]: say 'step 1', 'later' or 'eval'")


def _loss(args: tuple[str, ...], terms: dict) -> float:
    step = str(_step(args, 0))
    means = (terms.get(step) or {}).get("mean") or {}
    if len(args) < 2 or args[1] not in means:
        raise ClprError(f"loss[{'; '.join(args)}]: name a step and a term of {sorted(means)} "
                        f"(steps with loss terms: {sorted(terms)})")  # fmt: skip
    return float(means[args[1]])


def evaluate(fact: Fact, records: dict[str, list[ResultRecord]]) -> float:
    """The fact's value from ``records`` ({sweep name: its records}): its terms summed seed by
    seed over the seeds every row it names has (paired, as the tables' differences are), then
    their mean or standard deviation."""
    if fact.sweep not in records:
        raise ClprError(f"fact of sweep '{fact.sweep}': no such sweep in the ledger")
    mine = records[fact.sweep]
    trainers = {r.step_one["sha256"]: r for r in mine if r.step_one.get("trained_here")}
    by_row: dict[str, dict[int, ResultRecord]] = {}
    for r in mine:
        by_row.setdefault(r.cell.row, {})[r.cell.seed] = r
    rows = list(dict.fromkeys(args[0] for _, _, args in fact.terms))
    for row in rows:
        if row not in by_row:
            raise ClprError(f"fact of sweep '{fact.sweep}': no record of row '{row}'")
    seeds = sorted(set.intersection(*(set(by_row[row]) for row in rows)))
    if fact.seed is not None:
        if fact.seed not in seeds:
            raise ClprError(f"fact of sweep '{fact.sweep}': no record of row '{rows[0]}', "
                            f"seed {fact.seed}")  # fmt: skip
        seeds = [fact.seed]
    seeds = _paired_seeds(fact, seeds, [by_row[row] for row in rows])
    values = []
    for seed in seeds:
        value = sum(factor * _metric(metric, args, by_row[args[0]][seed], trainers)
                    for factor, metric, args in fact.terms)  # fmt: skip
        if math.isfinite(value):
            values.append(value)
    if not values:
        raise ClprError(f"fact of sweep '{fact.sweep}' ({rows[0]}): not recorded")
    if fact.statistic == "sd":
        if len(values) < 2:
            raise ClprError(f"fact of sweep '{fact.sweep}': sd of {len(values)} seed")
        return statistics.stdev(values)
    return statistics.fmean(values)


def _paired_seeds(fact: Fact, seeds: list[int], rows: list[dict[int, ResultRecord]]) -> list[int]:
    """The seeds whose records of every row pair with the first row's; none: refused."""
    unpaired = {seed: why for seed in seeds if (why := _unpaired(rows, seed)) is not None}
    if seeds and len(unpaired) == len(seeds):
        raise ClprError(f"fact of sweep '{fact.sweep}': no seed whose records pair "
                        f"(seed {seeds[0]}: {unpaired[seeds[0]]})")  # fmt: skip
    return [seed for seed in seeds if seed not in unpaired]


def _unpaired(rows: list[dict[int, ResultRecord]], seed: int) -> str | None:
    """'ROW and ROW: why' for the first row whose record at ``seed`` does not pair."""
    first = rows[0][seed]
    for row in rows[1:]:
        if (why := pair_problem(first, row[seed], precision=False)) is not None:
            return f"{first.cell.row} and {row[seed].cell.row}, {why}"
    return None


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
    differed and, ``strict`` or in a part of the page that begins with a ``STRICT`` line (up to
    its next top-level heading), for a decimal number of the prose without a source)."""
    problems, out = [], []
    prose = {n + first_line - 1 for n, _ in _prose_lines(text)}
    part = False  # inside a part of the page that begins with STRICT (until its next "# ")
    for number, line in enumerate(text.splitlines(keepends=True), start=first_line):
        if line.startswith("# "):
            part = False
        part = part or line.strip() == STRICT
        if number in prose:
            line = _sourced(line, number, records, problems)
            if strict or part:
                bare = _DECIMAL.findall(re.sub(r"`[^`]*`", "", FACT.sub("", line)))
                problems += [f"line {number}: {n} has no source (<!--= SWEEP: METRIC[ROW] -->)"
                             for n in bare]  # fmt: skip
        out.append(line)
    return "".join(out), problems
