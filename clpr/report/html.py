"""A self-contained report.html: the table and the figures embedded (base64), no external files."""

from __future__ import annotations

import base64
import html
import math

from clpr.report.tables import Table


def _img(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _table_html(table: Table) -> str:
    best = table.best()
    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.header)
    body = []
    for r, row in enumerate(table.rows):
        cells = []
        for c, v in enumerate(row):
            text = v if isinstance(v, str) else ("–" if not math.isfinite(v) else f"{v:.1f}")
            style = ' class="best"' if (r, c) in best else ""
            cells.append(f"<td{style}>{html.escape(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _retrieval_html(sections) -> str:
    if not sections:
        return ""
    parts = [
        "<h2>Where retrieval is right and wrong (after the last step)</h2>",
        "<p>Every query at its position: green correct top-1, red wrong (a thin line to where it "
        "was matched), grey no true match in the database. Below, the worst top-1 matches.</p>",
    ]
    for name, trajectory, views in sections:
        parts.append(f"<h3>{html.escape(name)}</h3>{_img(trajectory, name + ' retrieval map')}")
        parts += [_img(v, name + " worst matches") for v in views]
    return "".join(parts)


def report_html(
    title: str,
    table: Table,
    heatmaps: bytes,
    curves: bytes,
    notes: str = "",
    retrieval=(),
    *,
    learning: bytes | None = None,
) -> str:
    within = (
        ""
        if learning is None
        else f"<h2>Learning curves within the steps</h2>{_img(learning, 'learning curves')}"
    )
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 3px 8px; }}
td {{ text-align: right; }} td:first-child, td:nth-child(2) {{ text-align: left; }}
.best {{ font-weight: bold; background: #dfd; }} img {{ max-width: 100%; }}
</style></head><body>
<h1>{html.escape(title)}</h1>
<p>Final Recall@1 / Recall@1% (%) per environment after the last step; mR@1 and forgetting F over
the trained environments. Best per column in bold.</p>
{_table_html(table)}
<h2>Recall matrices</h2>{_img(heatmaps, "recall matrices")}
<h2>Recall@1 across steps</h2>{_img(curves, "recall curves")}
{within}
{_retrieval_html(retrieval)}
<p>{html.escape(notes)}</p>
</body></html>
"""
