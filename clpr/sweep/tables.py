"""The paper's table layouts from finished cells (pure: summaries in, Markdown/CSV text out).

* ``methods`` (Tables II, IV, V): rows = methods (triplet group, then contrastive), columns =
  backbones + overall, cells = mR@1 / F (means over seeds; overall = mean over backbones).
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
from clpr.sweep.spec import SweepSpec


def _mean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def _fmt(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{v:.2f}"


def _grouped(spec: SweepSpec):
    for group in ("triplet", "contrastive"):
        entries = [m for m in spec.methods if m.group == group]
        if entries:
            yield group, entries


def methods_table(spec: SweepSpec, done: dict[tuple[str, str], list[RunSummary]]):
    """``done[(method title, backbone)]``: finished runs (one per seed). Returns (markdown, csv)."""
    backbones = [b.name for b in spec.backbones]
    header = ["method"] + backbones + ["overall"]
    md = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    rows = []
    best_mr = {}
    cells = {}
    for _, entries in _grouped(spec):
        for m in entries:
            per_backbone = []
            for b in backbones:
                runs = done.get((m.title(), b), [])
                per_backbone.append(
                    (_mean([r.mean_recall for r in runs]), _mean([r.forgetting for r in runs]))
                )
            overall = (_mean([x[0] for x in per_backbone]), _mean([x[1] for x in per_backbone]))
            cells[m.title()] = per_backbone + [overall]
    for col in range(len(backbones) + 1):
        mrs = [v[col][0] for v in cells.values() if math.isfinite(v[col][0])]
        fs = [v[col][1] for v in cells.values() if math.isfinite(v[col][1])]
        best_mr[col] = (max(mrs) if mrs else None, min(fs) if fs else None)
    for group, entries in _grouped(spec):
        if len(list(_grouped(spec))) > 1:
            md.append(f"| *{group}* |" + " |" * (len(header) - 1))
        for m in entries:
            text = []
            for col, (mr, f) in enumerate(cells[m.title()]):
                a, b = _fmt(mr), _fmt(f)
                if best_mr[col][0] is not None and mr == best_mr[col][0]:
                    a = f"**{a}**"
                if best_mr[col][1] is not None and f == best_mr[col][1]:
                    b = f"**{b}**"
                text.append(f"{a} / {b}")
            md.append(f"| {m.title()} | " + " | ".join(text) + " |")
            rows.append([m.title(), group] + [x for mr_f in cells[m.title()] for x in mr_f])
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(
        ["method", "group"] + [f"{b} {k}" for b in backbones + ["overall"] for k in ("mR@1", "F")]
    )
    for row in rows:
        writer.writerow(row[:2] + ["" if not math.isfinite(v) else round(v, 4) for v in row[2:]])
    note = "\ncells: mR@1 / F (%), mean over seeds " + str(spec.seeds) + "; best in bold\n"
    return "\n".join(md) + "\n" + note, buf.getvalue()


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
                    _mean([float(r.recall_at_1[-1, r.environments.index(e)]) for r in runs])
                )
            md.append("| " + " | ".join([m.title(), *(_fmt(v) for v in values)]) + " |")
            writer.writerow(
                [m.title()] + ["" if not math.isfinite(v) else round(v, 4) for v in values]
            )
    return "\n".join(md) + "\n", buf.getvalue()
