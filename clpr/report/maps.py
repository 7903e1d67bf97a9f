"""Retrieval maps: where a run's model is right and wrong (``retrieval/step_N/<set>.npz``).

* ``trajectory_png``: every query at its position, coloured by its top-1 outcome (green correct,
  red wrong, grey no true match in the database), a thin line from each wrong one to where it was
  matched; multi-session pairs pooled (a query evaluated against several database runs is
  coloured by the share of them it gets right). One panel per run: side by side
  for two runs, forgetting shows as places that turned from correct to wrong.
* ``match_views_png``: the worst queries (largest distance between the query and its top-1) with
  the query scan, its top-1 and its true match from above, distances in metres and in
  descriptor space.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clpr.errors import ClprError
from clpr.eval.outcomes import CORRECT, NO_MATCH, WRONG
from clpr.report.figures import _png, _pyplot
from clpr.run.retrieval import RetrievalRecord

COLOURS = {CORRECT: "#1a9850", WRONG: "#d73027", NO_MATCH: "#9e9e9e"}  # RdYlGn's ends
NAMES = {CORRECT: "correct", WRONG: "wrong", NO_MATCH: "no true match"}


def _panel(ax, record: RetrievalRecord, title: str) -> None:
    """Each query scan once, coloured by the share of its evaluations whose top-1 is correct
    (multi-session: one per database run; single-session: one), grey when the database holds
    no true match; thin red lines from wrong ones to where they were matched."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    o = record.outcomes
    q_xy = record.xy(o.query_run, o.query)
    m_xy = record.xy(o.db_run, o.match)
    wrong = o.outcome == WRONG
    if wrong.any():
        segments = np.stack([q_xy[wrong], m_xy[wrong]], axis=1)[:, :, ::-1]  # (easting, northing)
        ax.add_collection(LineCollection(segments, colors="#d62728", linewidths=0.3, alpha=0.3))
    keys = o.query_run * (int(o.query.max(initial=0)) + 1) + o.query
    unique, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    counted = np.bincount(inverse, weights=(o.outcome != NO_MATCH), minlength=len(unique))
    correct = np.bincount(inverse, weights=(o.outcome == CORRECT), minlength=len(unique))
    xy = q_xy[first]
    none = counted == 0
    ax.scatter(xy[none, 1], xy[none, 0], s=7, c=COLOURS[NO_MATCH], linewidths=0)
    share = correct[~none] / counted[~none]
    order = np.argsort(-share, kind="stable")  # the wrong ones drawn last, on top
    ax.scatter(xy[~none][order, 1], xy[~none][order, 0], s=7, c=share[order], cmap="RdYlGn",
               vmin=0.0, vmax=1.0, linewidths=0)  # fmt: skip
    counts = {code: int((o.outcome == code).sum()) for code in (CORRECT, WRONG, NO_MATCH)}
    handles = [
        Line2D([], [], marker="o", ls="", color=COLOURS[c], label=f"{NAMES[c]} ({counts[c]})")
        for c in (CORRECT, WRONG, NO_MATCH)
    ]
    ax.legend(
        handles=handles, fontsize=7, loc="best", title="top-1 of each query", title_fontsize=7
    )
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("easting (m)")
    ax.set_ylabel("northing (m)")
    ax.set_aspect("equal", adjustable="datalim")


def trajectory_png(panels: list[tuple[str, RetrievalRecord]]) -> bytes:
    """One panel per (label, record) of the same evaluation set, side by side."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 5), squeeze=False)
    for ax, (label, record) in zip(axes[0], panels):
        m = record.meta
        title = (f"{m['set']} — {label}, step {m['step']}\n"
                 f"Recall@1 {m['recall_at_1']:.1f} %")  # fmt: skip
        _panel(ax, record, title)
    fig.tight_layout()
    return _png(fig)


def worst_queries(record: RetrievalRecord, count: int = 3) -> np.ndarray:
    """Rows of the wrong queries whose top-1 is farthest from them."""
    wrong = np.flatnonzero(record.outcomes.outcome == WRONG)
    error = record.geo_error()[wrong]
    return wrong[np.argsort(-error, kind="stable")[:count]]


def match_views_png(record: RetrievalRecord, label: str, count: int = 3) -> bytes | None:
    """Query, top-1 and true match from above for the worst queries; None when no query is
    wrong or the scans are not where the record says (``root``)."""
    from clpr.data import pointnetvlad as pnv

    rows = worst_queries(record, count)
    if len(rows) == 0:
        return None
    root = Path(record.meta["root"])
    o = record.outcomes
    plt = _pyplot()
    fig, axes = plt.subplots(len(rows), 3, figsize=(9, 3.1 * len(rows)), squeeze=False)
    error = record.geo_error()
    for ax_row, r in zip(axes, rows):
        scans = [
            ("query", o.query_run[r], o.query[r]),
            ("top-1", o.db_run[r], o.match[r]),
            ("true match", o.db_run[r], o.truth[r]),
        ]
        q_xy = record.positions[o.query_run[r]][o.query[r]]
        for ax, (what, run, scan) in zip(ax_row, scans):
            ax.set_xticks([]), ax.set_yticks([])
            if scan < 0:
                ax.set_title(f"{what}: none in the database", fontsize=8)
                continue
            try:
                cloud = pnv.read_cloud(root / record.rel_paths[run][scan])
            except ClprError:
                plt.close(fig)
                return None
            ax.scatter(cloud[:, 0], cloud[:, 1], s=0.3, c=cloud[:, 2], cmap="viridis")
            ax.set_aspect("equal")
            metres = float(np.linalg.norm(record.positions[run][scan] - q_xy))
            note = f"{metres:.1f} m from the query" if what != "query" else f"row {r}"
            if what == "top-1":
                note += f"\ndescriptor distance {o.descriptor_distance[r]:.3f}"
            if what == "true match":
                note += f"\ndescriptor distance {o.truth_distance[r]:.3f}"
            ax.set_title(f"{what}: {note}", fontsize=8)
        ax_row[0].set_ylabel(f"error {error[r]:.0f} m", fontsize=8)
    fig.suptitle(f"{record.meta['set']} — {label}: worst top-1 matches (from above)", fontsize=10)
    fig.tight_layout()
    return _png(fig)


def summary(record: RetrievalRecord) -> dict:
    o = record.outcomes
    return {NAMES[c]: int((o.outcome == c).sum()) for c in (CORRECT, WRONG, NO_MATCH)}
