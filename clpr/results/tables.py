"""The paper's table layouts from finished cells (pure: summaries in, Markdown/CSV text out).

* ``methods`` (Tables II, IV, V): rows = methods (triplet group, then contrastive), columns =
  backbones + overall, cells = mR@1 / F (mean ± std over seeds; overall = per seed the mean
  over backbones), and with several seeds the paired differences to a reference row.
* ``generalization`` (Table III): R@1 of the evaluation-only environments (e.g. ``unseen``)
  after the last step, per backbone.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from clpr.protocol import load_protocol
from clpr.report.summary import RunSummary
from clpr.results.seeds import Spread, paired, spread
from clpr.results.spec import SweepSpec


def _grouped(spec: SweepSpec):
    for group in ("triplet", "contrastive"):
        entries = [m for m in spec.methods if m.group == group]
        if entries:
            yield group, entries


def methods_table(
    spec: SweepSpec,
    done: dict[tuple[str, str], list[RunSummary]],
    rising: frozenset[str] = frozenset(),
    unpaired: dict[tuple[str, str, int], str] | None = None,
):
    """``done[(method title, backbone)]``: finished runs (one per seed). Returns (markdown, csv).
    With several seeds a cell is mean ± std, and a second table gives every row's paired
    difference to the reference row (``spec.reference``, default the last), leaving out the
    seeds ``unpaired[(title, backbone, seed)]`` says why they do not pair (another machine,
    another step 1). ``rising``: the titles of rows with a cell whose step had not levelled
    off, marked †."""
    backbones = [b.name for b in spec.backbones]
    header = ["method"] + backbones + ["overall"]
    md = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    per_seed = {}  # title -> [ {seed: (mR@1, F)} per backbone ]
    cells = {}  # title -> [(Spread mR@1, Spread F)] per backbone + overall
    for _, entries in _grouped(spec):
        for m in entries:
            by_backbone = []
            for b in backbones:
                runs = done.get((m.title(), b), [])
                by_backbone.append({r.seed: (r.mean_recall, r.forgetting) for r in runs})
            per_seed[m.title()] = by_backbone
            cells[m.title()] = [_spreads(values) for values in by_backbone] + [
                _overall(by_backbone)
            ]
    best = {}
    for col in range(len(backbones) + 1):
        mrs = [v[col][0].mean for v in cells.values() if math.isfinite(v[col][0].mean)]
        fs = [v[col][1].mean for v in cells.values() if math.isfinite(v[col][1].mean)]
        best[col] = (max(mrs) if mrs else None, min(fs) if fs else None)
    rows = []
    for group, entries in _grouped(spec):
        if len(list(_grouped(spec))) > 1:
            md.append(f"| *{group}* |" + " |" * (len(header) - 1))
        for m in entries:
            text = []
            for col, (mr, f) in enumerate(cells[m.title()]):
                a, b = mr.text(), f.text()
                if best[col][0] is not None and mr.mean == best[col][0]:
                    a = f"**{a}**"
                if best[col][1] is not None and f.mean == best[col][1]:
                    b = f"**{b}**"
                text.append(f"{a} / {b}")
            mark = " †" if m.title() in rising else ""
            md.append(f"| {m.title()}{mark} | " + " | ".join(text) + " |")
            stats = [x for mr_f in cells[m.title()] for s in mr_f for x in (s.mean, s.std)]
            rows.append([m.title(), group] + stats)
    seeds_note = "mean over seeds" if len(spec.seeds) < 2 else "mean ± std over seeds"
    note = (f"\ncells: mR@1 / F (%), {seeds_note} (each row over those of {spec.seeds} it has; "
            f"one seed: no ±); best mean in bold\n")  # fmt: skip
    if rising:
        note += "† a cell of this row has a step that had not levelled off (learning curves)\n"
    text = "\n".join(md) + "\n" + note
    if len(spec.seeds) > 1:
        text += "\n" + _paired_table(spec, backbones, per_seed, unpaired or {})
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(
        ["method", "group"]
        + [
            f"{b} {k} {s}"
            for b in backbones + ["overall"]
            for k in ("mR@1", "F")
            for s in ("mean", "std")
        ]
    )
    for row in rows:
        writer.writerow(row[:2] + ["" if not math.isfinite(v) else round(v, 4) for v in row[2:]])
    return text, buf.getvalue()


def _spreads(values: dict) -> tuple[Spread, Spread]:
    return spread([v[0] for v in values.values()]), spread([v[1] for v in values.values()])


def _overall(by_backbone: list[dict]) -> tuple[Spread, Spread]:
    """Per seed the mean over backbones (seeds that have every backbone), then the spread."""
    seeds = set.intersection(*(set(v) for v in by_backbone)) if by_backbone else set()
    return (
        spread([np.mean([v[s][0] for v in by_backbone]) for s in sorted(seeds)]),
        spread([np.mean([v[s][1] for v in by_backbone]) for s in sorted(seeds)]),
    )


def reference_title(spec: SweepSpec) -> str:
    """The row paired differences are taken to (a reference naming no row is refused with the
    sweep file: ``SweepSpec``)."""
    if spec.reference is None:
        return [m.title() for _, entries in _grouped(spec) for m in entries][-1]
    return spec.reference


def _paired_table(spec: SweepSpec, backbones: list[str], per_seed: dict, unpaired: dict) -> str:
    ref = reference_title(spec)
    header = ["method − " + ref] + backbones
    md = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    left_out = []
    for title, by_backbone in per_seed.items():
        if title == ref:
            continue
        text = []
        for col, backbone in enumerate(backbones):
            row, base = by_backbone[col], per_seed[ref][col]
            odd = {s: why for (t, b, s), why in unpaired.items() if (t, b) == (title, backbone)}
            row = {s: v for s, v in row.items() if s not in odd}
            left_out += [f"{title} ({backbone}) seed {s}: {why}" for s, why in odd.items()]
            d_mr = paired({s: v[0] for s, v in row.items()}, {s: v[0] for s, v in base.items()})
            d_f = paired({s: v[1] for s, v in row.items()}, {s: v[1] for s, v in base.items()})
            text.append(f"{d_mr.text()} / {d_f.text()}")
        md.append(f"| {title} | " + " | ".join(text) + " |")
    note = (
        "\npaired differences to the reference, seed by seed: Δ mR@1 / Δ F, mean ± std of the "
        "per-seed differences (seeds agreeing on the sign / seeds)\n"
    )
    if left_out:
        note += f"not set side by side with {ref} (not counted): {'; '.join(left_out)}\n"
    return "\n".join(md) + "\n" + note


def generalization_table(spec: SweepSpec, done: dict[tuple[str, str], list[RunSummary]]):
    backbones = [b.name for b in spec.backbones]
    some = next((runs[0] for runs in done.values() if runs), None)
    if some is not None:
        targets = [e for e in some.environments if e not in some.trained]
    else:  # no cell finished yet: the protocol names the unseen environments
        protocol = load_protocol(spec.protocol)
        trained = protocol.trained_environments()
        targets = [e for e in protocol.environments if e not in trained]
    columns = [(b, e) for b in backbones for e in targets]
    header = ["method"] + [f"{b} {e} R@1" for b, e in columns]
    md = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    for _, entries in _grouped(spec):
        for m in entries:
            values = []
            for b, e in columns:
                runs = done.get((m.title(), b), [])
                values.append(
                    spread([float(r.recall_at_1[-1, r.environments.index(e)]) for r in runs])
                )
            md.append("| " + " | ".join([m.title(), *(v.text() for v in values)]) + " |")
            writer.writerow(
                [m.title()]
                + ["" if not math.isfinite(v.mean) else round(v.mean, 4) for v in values]
            )
    return "\n".join(md) + "\n", buf.getvalue()
