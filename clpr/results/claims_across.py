"""One claim stated by several sweeps (the same table on two schedules, say), its verdicts side
by side (pure).

Claims are matched by their text and backbone; sweeps that state the same claims form one
table, a column each, in the order the sweeps are given.
"""

from __future__ import annotations

import math

from clpr.results.claims import Verdict


def _cell(verdict: Verdict | None) -> str:
    if verdict is None:
        return "–"
    if not verdict.seeds:
        return verdict.outcome
    return f"{verdict.text()}, {verdict.margin:+.2f}" if math.isfinite(verdict.margin) else "–"


def claims_across_sweeps(sweeps: list[tuple[str, list[tuple[str, Verdict]]]]) -> str:
    """``sweeps``: (sweep name, its (backbone, verdict) list). Markdown: a table per set of
    sweeps stating the same claims ('' when no claim is stated by two sweeps)."""
    stated: dict[tuple[str, str], dict[str, Verdict]] = {}
    for name, verdicts in sweeps:
        for backbone, verdict in verdicts:
            stated.setdefault((verdict.claim.text, backbone), {})[name] = verdict
    order = [name for name, _ in sweeps]
    groups: dict[tuple[str, ...], list[tuple[str, str]]] = {}
    for key, by_sweep in stated.items():
        if len(by_sweep) > 1:
            names = tuple(n for n in order if n in by_sweep)
            groups.setdefault(names, []).append(key)
    tables = []
    for names, keys in groups.items():
        lines = ["| claim | backbone | " + " | ".join(names) + " |",
                 "|---|---|" + "---|" * len(names)]  # fmt: skip
        for text, backbone in keys:
            cells = [_cell(stated[(text, backbone)].get(n)) for n in names]
            lines.append(f"| `{text}` | {backbone} | " + " | ".join(cells) + " |")
        tables.append("\n".join(lines) + "\n")
    if not tables:
        return ""
    note = (
        "\neach sweep's verdict seed by seed (seeds holding / seeds) and left − right, mean over "
        "seeds\n"
    )
    return "### The paper's claims, sweep beside sweep\n\n" + "\n".join(tables) + note
