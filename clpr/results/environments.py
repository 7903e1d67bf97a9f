"""Each record's Recall@1 on every environment after its last step (pure): where a row's
mR@1 gains or loses, seed by seed, so that an explanation citing one environment (a new
environment learnt less, an old one kept better) reads its numbers from the page."""

from __future__ import annotations

import csv
import io
import math


def environment_table(records: list) -> tuple[str, str]:
    """(Markdown, CSV), one line per row and seed (empty without records); the environments in
    the protocol's order, those no step trained marked 'unseen'."""
    found = sorted(records, key=lambda x: (x[1].cell.row, x[1].cell.seed))
    if not found:
        return "", ""
    environments: list[str] = []
    for _, record in found:
        for env in record.produced["environments"]:
            if env not in environments:
                environments.append(env)
    trained = {e for _, r in found for e in r.produced.get("trained", [])}
    head = [env if env in trained or "unseen" in env else f"{env} (unseen)" for env in environments]
    buf, table = io.StringIO(), io.StringIO()
    writer = csv.writer(table)
    writer.writerow(["row", "seed", *environments])
    buf.write(f"| row / seed | {' | '.join(head)} |\n")
    buf.write("|---|" + "---|" * len(head) + "\n")
    for _, record in found:
        final = dict(zip(record.produced["environments"], record.produced["recall_at_1"][-1]))
        cells = [_value(final.get(env)) for env in environments]
        buf.write(f"| {record.cell.row} / {record.cell.seed} | {' | '.join(cells)} |\n")
        writer.writerow([record.cell.row, record.cell.seed, *[final.get(e) for e in environments]])
    buf.write("\nRecall@1 (%) on each environment after the last step, seed by seed\n")
    return buf.getvalue(), table.getvalue()


def _value(recall) -> str:
    if recall is None or not math.isfinite(float(recall)):
        return "–"
    return f"{float(recall):.1f}"
