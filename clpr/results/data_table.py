"""The continual-learning ratios each record's steps trained at (pure), read from
``produced.data`` and ``produced.batch_sizes``: a benchmark is in the paper's regime when its
memory and final batch are the paper's share of an environment (``clpr.engine.plan``'s limits).
"""

from __future__ import annotations

import csv
import io

from clpr.engine.plan import FINAL_BATCH_MAX, MEMORY_OF_OLD_MAX, MEMORY_OF_STEP_MAX


def data_table(records: list) -> tuple[str, str]:
    """(Markdown, CSV): one line per row, seed and step with data ('' without any)."""
    found = sorted(records, key=lambda x: (x[1].cell.row, x[1].cell.seed))
    lines = []
    for _, record in found:
        data = record.produced.get("data") or {}
        batches = record.produced.get("batch_sizes") or {}
        old: list[int] = []
        for step in sorted(data, key=int):
            d = data[step]
            # a shared step 1's batches are its trainer's record's (None: not logged here)
            final = max(batches[step]) if step in batches else None
            items = d["train_scans"] + d["memory_clouds"]
            of_old = d["memory_clouds"] / min(old) if old and d["memory_clouds"] else None
            of_scans = None if final is None else final / d["train_scans"]
            lines.append((record.cell.row, record.cell.seed, int(step), d["train_scans"],
                          d["memory_clouds"], d["memory_clouds"] / items, of_old, final,
                          of_scans, d["updates"]))  # fmt: skip
            old.append(d["train_scans"])
    if not lines:
        return "", ""
    buf, table = io.StringIO(), io.StringIO()
    writer = csv.writer(table)
    writer.writerow(["row", "seed", "step", "train_scans", "memory_clouds", "memory_of_step",
                     "memory_of_old", "final_batch", "final_batch_of_scans", "updates"])
    buf.write("| row / seed | step | training scans | memory clouds | memory / step's items | "
              "memory / smallest old environment | final batch | final batch / scans | "
              "updates |\n|---|---|---|---|---|---|---|---|---|\n")  # fmt: skip
    for row, seed, step, scans, memory, of_step, of_old, final, of_scans, updates in lines:
        old_text = "–" if of_old is None else f"{of_old:.1%}"
        batch_text = "–" if final is None else str(final)
        share_text = "–" if of_scans is None else f"{of_scans:.1%}"
        buf.write(f"| {row} / {seed} | {step} | {scans} | {memory} | {of_step:.1%} | {old_text} | "
                  f"{batch_text} | {share_text} | {updates} |\n")  # fmt: skip
        writer.writerow([row, seed, step, scans, memory, round(of_step, 4),
                         None if of_old is None else round(of_old, 4), final,
                         None if of_scans is None else round(of_scans, 4), updates])  # fmt: skip
    buf.write(f"\nwhat each step trained on, from the records: the paper's regime within 2x is a "
              f"memory of at most {MEMORY_OF_STEP_MAX:.0%} of a later step's items and "
              f"{MEMORY_OF_OLD_MAX:.0%} of an old environment, a final batch of at most "
              f"{FINAL_BATCH_MAX:.0%} of the step's scans (joint training: one step over every "
              f"environment)\n")  # fmt: skip
    return buf.getvalue(), table.getvalue()
