"""Top-view PNGs of a few scans per environment, so a person can see the environments differ."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clpr.data import pointnetvlad as pnv
from clpr.data.layout import read_layout
from clpr.io.atomic import atomic_write


def _sample_scans(root: Path, env: str, count: int) -> list[tuple[str, np.ndarray]]:
    layout = read_layout(root / env)
    run = layout.test_runs[0]
    scans = pnv.list_run(root, env, run, layout.test_folder, layout.test_csv)
    picks = np.linspace(0, len(scans.rel_paths) - 1, count).round().astype(int)
    return [(scans.rel_paths[i], pnv.read_cloud(root / scans.rel_paths[i])) for i in picks]


def render_environment(root: Path, env: str, out_png: Path, count: int = 4) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scans = _sample_scans(root, env, count)
    fig, axes = plt.subplots(1, count, figsize=(3.2 * count, 3.4), constrained_layout=True)
    for ax, (rel, cloud) in zip(np.atleast_1d(axes), scans):
        order = np.argsort(cloud[:, 2])  # draw high points last so facades stay visible
        lo, hi = np.percentile(cloud[:, 2], [2, 98])
        ax.scatter(
            cloud[order, 0],
            cloud[order, 1],
            c=cloud[order, 2],
            s=0.6,
            cmap="viridis",
            vmin=lo,
            vmax=hi,
            linewidths=0,
        )
        ax.set_xlim(-1, 1), ax.set_ylim(-1, 1), ax.set_aspect("equal")
        ax.set_xticks([]), ax.set_yticks([])
        ax.set_title(Path(rel).stem, fontsize=8)
    fig.suptitle(f"{env}: top view of {count} test scans (colour = height)", fontsize=10)
    with atomic_write(out_png, "wb") as handle:
        fig.savefig(handle, format="png", dpi=110)
    plt.close(fig)
    return out_png
