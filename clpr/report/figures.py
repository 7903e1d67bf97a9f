"""PNG figures with matplotlib (Agg backend, no display): recall-matrix heat-maps side by side
(the paper's Fig. 4), each environment's Recall@1 across steps, and learning curves within the
steps (``eval.curve_every``)."""

from __future__ import annotations

import io

import numpy as np

from clpr.report.summary import RunSummary


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    _pyplot().close(fig)
    return buf.getvalue()


def heatmaps_png(runs: list[RunSummary], columns: int = 5) -> bytes:
    """One heat-map per run (rows = steps, columns = environments, values in the cells), in the
    order given, at most ``columns`` to a line so that a ten-row table stays readable."""
    plt = _pyplot()
    width = max(len(r.environments) for r in runs)
    height = max(len(r.steps) for r in runs)
    across = min(columns, len(runs))
    lines = -(-len(runs) // across)
    fig, axes = plt.subplots(
        lines,
        across,
        figsize=(1.0 + 1.1 * width * across, (1.5 + 0.6 * height) * lines),
        squeeze=False,
    )
    for ax in axes.flat[len(runs) :]:
        ax.set_visible(False)
    for ax, run in zip(axes.flat, runs):
        _heatmap(ax, run)
    fig.tight_layout()
    return _png(fig)


def _heatmap(ax, run: RunSummary) -> None:
    ax.imshow(
        np.ma.masked_invalid(run.recall_at_1), vmin=0, vmax=100, cmap="viridis", aspect="auto"
    )
    for (i, j), v in np.ndenumerate(run.recall_at_1):
        if np.isfinite(v):
            color = "black" if v > 60 else "white"
            ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=8, color=color)
    ax.set_xticks(range(len(run.environments)), run.environments, rotation=30, ha="right")
    ax.set_yticks(range(len(run.steps)), run.steps)
    f = "–" if not np.isfinite(run.forgetting) else f"{run.forgetting:.1f}"
    ax.set_title(f"{run.label}\nmR@1 {run.mean_recall:.1f}  F {f}", fontsize=9)
    ax.set_ylabel("after step")


def curves_png(runs: list[RunSummary]) -> bytes:
    """For each environment, Recall@1 across steps, one line per run."""
    plt = _pyplot()
    envs: list[str] = []
    for run in runs:
        envs += [e for e in run.environments if e not in envs]
    fig, axes = plt.subplots(
        1, len(envs), figsize=(2.6 * len(envs), 2.6), squeeze=False, sharey=True
    )
    for ax, env in zip(axes[0], envs):
        for run in runs:
            if env not in run.environments:
                continue
            values = run.recall_at_1[:, run.environments.index(env)]
            steps = np.arange(1, len(values) + 1)
            ax.plot(steps, values, marker="o", label=run.label)
        ax.set_title(env, fontsize=9)
        ax.set_xlabel("step")
        ax.set_xticks(range(1, max(len(r.steps) for r in runs) + 1))
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("Recall@1 (%)")
    axes[0][-1].legend(fontsize=7, loc="best")
    return _png(fig)


def learning_curves_png(curves: list[tuple[str, list[dict]]]) -> bytes:
    """One panel per run (label, rows of ``RunFolder.curve``): Recall@1 of each
    environment against the epochs trained, step boundaries dashed."""
    plt = _pyplot()
    fig, axes = plt.subplots(
        1, len(curves), figsize=(4.2 * len(curves), 3.0), squeeze=False, sharey=True
    )
    for ax, (label, rows) in zip(axes[0], curves):
        envs = list(dict.fromkeys(r["environment"] for r in rows))
        for env in envs:
            points = [
                (r["global_epoch"], r["recall_at_1"]) for r in rows if r["environment"] == env
            ]
            ax.plot(*zip(*points), marker=".", label=env)
        last = {}  # each step's last point: the step boundaries
        for r in rows:
            last[r["step"]] = max(last.get(r["step"], 0), r["global_epoch"])
        for x in sorted(last.values())[:-1]:
            ax.axvline(x, color="grey", linestyle="--", linewidth=0.8)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("epochs trained")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[0][0].set_ylabel("Recall@1 (%)")
    return _png(fig)
