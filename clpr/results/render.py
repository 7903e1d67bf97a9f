"""Tables, claims and mean recall matrices from result records (pure: records in, text out).

Records average over seeds only when they are one row (the same definition but the seed), and
pair seed by seed only on the same step 1: records that share a step-1 definition (backbone,
seed, loss kind, step-1 config) must share its weights, or they are refused in one line.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

from clpr.errors import ClprError
from clpr.report.summary import RunSummary
from clpr.results import seeds, tables
from clpr.results.claims import Verdict, evaluate, parse_claim
from clpr.results.cost import cost_table
from clpr.results.data_table import data_table
from clpr.results.environments import environment_table
from clpr.results.pairing import pair_problem
from clpr.results.plateau import floor_of, levelling, plateau_table, step_one_trends
from clpr.results.record import ResultRecord
from clpr.results.spec import SweepSpec
from clpr.results.summary import summary_of


@dataclass
class Rendered:
    markdown: str
    csv: str
    means: list[RunSummary]  # the mean recall matrix of every row with several seeds
    verdicts: list[tuple[str, Verdict]]  # (backbone, verdict)
    claims: str  # the claims table ("" without claims)
    tables: dict  # {table name: (markdown, csv)} of every table the sweep file asks for


def check_pairing(records: list[tuple[str, ResultRecord]]) -> None:
    """``records``: (where, record). Refuses a row whose seeds are not one experiment and a
    seed whose cells claim one step 1 but continued from different weights."""
    rows: dict[tuple, tuple[str, ResultRecord]] = {}
    firsts: dict[tuple, tuple[str, ResultRecord]] = {}
    for where, r in records:
        key = (r.cell.backbone, r.cell.row)
        if key in rows and rows[key][1].row_sha256 != r.row_sha256:
            raise ClprError(
                f"{where}: does not average with {rows[key][0]} (row '{r.cell.row}', "
                f"{r.cell.backbone}: another definition apart from the seed, e.g. protocol or "
                f"schedule)"
            )
        rows.setdefault(key, (where, r))
        first = r.pairing_key
        if first in firsts and firsts[first][1].step_one["sha256"] != r.step_one["sha256"]:
            theirs = firsts[first][1].step_one["sha256"][:12]
            raise ClprError(
                f"{where}: does not pair with {firsts[first][0]}: the same step 1 by definition "
                f"but other weights ({r.step_one['sha256'][:12]} vs {theirs}); re-run seed "
                f"{r.cell.seed}'s cells of that step 1 (clpr sweep does)"
            )
        firsts.setdefault(first, (where, r))


def _unpaired_with_reference(spec: SweepSpec, records: list[tuple[str, ResultRecord]]) -> dict:
    """{(row, backbone, seed): why} for each record that does not pair with the reference row's
    record of its backbone and seed (``pair_problem``; rows that set other precisions on one
    CPU measure precision, and pair): the paired table leaves it out."""
    ref = tables.reference_title(spec)
    refs = {(r.cell.backbone, r.cell.seed): r for _, r in records if r.cell.row == ref}
    out = {}
    for _, r in records:
        other = refs.get((r.cell.backbone, r.cell.seed))
        if other is not None and (why := pair_problem(r, other, precision=False)) is not None:
            out[(r.cell.row, r.cell.backbone, r.cell.seed)] = why
    return out


def render(
    spec: SweepSpec,
    records: list[tuple[str, ResultRecord]],
    floors: dict | None = None,
    step_ones: dict | None = None,
) -> Rendered:
    """``floors``: the training-free floors recorded for the records' data, by prepared sha256
    (``clpr.results.floor.floors_under``); a step at or below its floor has not levelled off."""
    check_pairing(records)
    titles = {m.title() for m in spec.methods}
    done: dict[tuple[str, str], list[RunSummary]] = {}
    for where, r in sorted(records, key=lambda x: (x[1].cell.row, x[1].cell.seed)):
        if r.cell.row not in titles:
            raise ClprError(f"{where}: row '{r.cell.row}' is not in sweep '{spec.name}'")
        done.setdefault((r.cell.row, r.cell.backbone), []).append(summary_of(r, where))
    shown = spec.model_copy(update={"seeds": sorted({r.cell.seed for _, r in records})})
    if not shown.seeds:
        shown = spec
    # a cell that took its step 1 is judged on it too, wherever in the ledger it was trained
    firsts = {**(step_ones or {}), **step_one_trends(records)}
    levels = {  # each record's curves read once
        id(r): levelling(r, floor_of(r, floors), firsts.get(r.step_one.get("sha256")))
        for _, r in records
    }
    rising = frozenset(r.cell.row for _, r in records if levels[id(r)][0] == "no")
    unpaired = _unpaired_with_reference(spec, records)
    md, csv_text = tables.methods_table(shown, done, rising, unpaired)
    built = {"methods": (md, csv_text)}
    parts = [md]
    if "generalization" in spec.tables:
        built["generalization"] = tables.generalization_table(shown, done)
        parts.append(
            "unseen environments, Recall@1 (%) after the last step:\n\n"
            + built["generalization"][0]
        )
    if "cost" in spec.tables:
        built["cost"] = cost_table([r for _, r in records], [m.title() for m in spec.methods])
        parts.append(built["cost"][0])
    verdicts = _verdicts(spec, records, levels)
    claims = _claims_table(verdicts) if verdicts else ""
    if claims:
        parts.append(claims)
    if "environments" in spec.tables:
        built["environments"] = environment_table(records)
        parts.append(built["environments"][0])
    if "data" in spec.tables:
        built["data"] = data_table(records)
        if built["data"][0]:
            parts.append(built["data"][0])
    levelled = plateau_table(records, floors)
    if levelled:
        parts.append(levelled)
    row_at = {m.title(): i for i, m in enumerate(spec.methods)}  # the sweep file's order
    backbone_at = {b.name: i for i, b in enumerate(spec.backbones)}
    means = [
        seeds.mean_matrix_run(runs, f"{title} — {backbone}, mean of {len(runs)} seeds")
        for (title, backbone), runs in sorted(
            done.items(), key=lambda kv: (backbone_at.get(kv[0][1], 0), row_at.get(kv[0][0], 0))
        )
        if len(runs) > 1
    ]
    return Rendered("\n".join(parts), csv_text, means, verdicts, claims, built)


def _verdicts(spec: SweepSpec, records: list[tuple[str, ResultRecord]], levels: dict):
    """Each claim per backbone over the seeds whose two cells pair (one machine, one step 1),
    with the levelling of the cells it counts (``levels``: each record's, by ``id``)."""
    cells: dict[tuple[str, str], dict[int, tuple]] = {}  # (record, mR@1 and F, levelling)
    for _, r in records:
        summary = summary_of(r)
        values = {"mR@1": summary.mean_recall, "F": summary.forgetting}
        cells.setdefault((r.cell.row, r.cell.backbone), {})[r.cell.seed] = (r, values,
                                                                            levels[id(r)])
    out = []
    for text in spec.claims:
        claim = parse_claim(text)
        for backbone in [b.name for b in spec.backbones]:
            out.append((backbone, _verdict(claim, backbone, spec, cells)))
    return out


def _verdict(claim, backbone: str, spec: SweepSpec, cells) -> Verdict:
    left = cells.get((claim.left.row, backbone), {})
    right = cells.get((claim.right.row, backbone), {})
    per_seed = {m.title(): {} for m in spec.methods}
    excluded, states, rising = [], [], []
    for seed in sorted(set(left) & set(right)):
        pair = [left[seed], right[seed]]
        problem = pair_problem(pair[0][0], pair[1][0])
        if problem is not None:
            excluded.append((seed, problem))
            continue
        for record, values, (state, detail) in pair:
            if math.isfinite(values["mR@1"]):
                per_seed[record.cell.row][seed] = values
            states.append(state)
            if state == "no":
                rising.append(f"{record.cell.row} seed {seed} {detail}")
    state = "no" if "no" in states else ("yes" if states and set(states) == {"yes"} else
                                         "unmeasured")  # fmt: skip
    return evaluate(claim, per_seed, tuple(excluded), (state, "; ".join(dict.fromkeys(rising))))


# each outcome as a count of claims says it
OUTCOMES = {"holds": "hold", "does not hold": "do not hold", "within noise": "within noise",
            "not levelled": "not levelled", "no paired seeds": "without paired seeds",
            "no finished seeds": "without finished seeds"}  # fmt: skip


def verdict_counts(verdicts: list[tuple[str, Verdict]]) -> str:
    """One line: how many of the claims hold, do not, are within noise, are not levelled, or
    have no seed to rest on yet."""
    counts = {o: sum(v.outcome == o for _, v in verdicts) for o in OUTCOMES}
    parts = [f"{n} {OUTCOMES[o]}" for o, n in counts.items() if n]
    n = len(verdicts)
    return f"**{n} claim{'' if n == 1 else 's'}:** " + ", ".join(parts) + "\n"


def _claims_table(verdicts: list[tuple[str, Verdict]]) -> str:
    buf = io.StringIO()
    buf.write(verdict_counts(verdicts) + "\n")
    buf.write("| claim | backbone | left − right, mean over seeds | verdict | levelled |\n"
              "|---|---|---|---|---|\n")  # fmt: skip
    for backbone, v in verdicts:
        margin = "–" if not math.isfinite(v.margin) else f"{v.margin:+.2f}"
        buf.write(f"| `{v.claim.text}` | {backbone} | {margin} | {v.text()} | {v.levelling} |\n")
    buf.write(
        "\nclaims seed by seed: *holds* on every seed, *does not hold* on none, *within noise* "
        "when the seeds disagree; a seed counts only where its two cells ran on one machine "
        "(CPU, kernels, precision) from one step 1; *not levelled* where a counted cell's step "
        "still rose (levelled: yes, no, or unmeasured without 5 curve points in a step's last "
        "third)\n"
    )
    return buf.getvalue()
