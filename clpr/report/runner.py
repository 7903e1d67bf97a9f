"""``write_report``: the one place the report touches files. The folder is built under a
temporary name and moved into place complete (no half-written report)."""

from __future__ import annotations

from pathlib import Path

from clpr.errors import ClprError
from clpr.io.atomic import staging_dir
from clpr.report import figures, html, maps, tables
from clpr.report.summary import RunSummary, load_run
from clpr.run import RunFolder

FILES = ("results.md", "results.csv", "heatmaps.png", "curves.png", "report.html")
OPTIONAL_FILES = ("learning-curves.png",)  # runs trained with eval.curve_every


def _is_report(folder: Path) -> bool:
    def ours(name: str) -> bool:
        return name in FILES + OPTIONAL_FILES or (
            name.startswith(("map-", "matches-")) and name.endswith(".png")
        )

    return (
        folder.is_dir()
        and (folder / "report.html").is_file()
        and all(ours(p.name) for p in folder.iterdir())
    )


def _retrieval_figures(runs: list[RunSummary]) -> list[tuple[str, str, bytes, list]]:
    """Per evaluation set (after each run's last step): (set, file, trajectory map of every run
    that has it side by side, [(file, match views png)])."""
    by_set: dict[str, list] = {}
    for k, run in enumerate(runs):
        for name, record in RunFolder(run.path).retrieval_records().items():
            by_set.setdefault(name, []).append((k, run.label, record))
    out = []
    for name, entries in sorted(by_set.items()):
        slug = "".join(c if c.isalnum() or c in "-_" else "-" for c in name)
        trajectory = maps.trajectory_png([(label, record) for _, label, record in entries])
        views = []
        for k, label, record in entries:
            png = maps.match_views_png(record, label)
            if png is not None:
                views.append((f"matches-{slug}-{k + 1}.png", png))
        out.append((name, f"map-{slug}.png", trajectory, views))
    return out


def write_report(
    run_dirs: list[Path],
    out: Path,
    title: str = "clpr report",
    force: bool = False,
    labels: list[str] | None = None,
) -> tuple[tables.Table, list[RunSummary]]:
    """``labels``: one per run folder (a sweep's row titles), else the method and its params."""
    if not run_dirs:
        raise ClprError("report: give at least one run folder")
    runs = [load_run(Path(d)) for d in run_dirs]
    for run, label in zip(runs, labels or []):
        run.label = label
    labels = [r.label for r in runs]
    for run in runs:  # same method twice (other backbone/seed/setting): say which folder
        if labels.count(run.label) > 1:
            run.label = f"{run.label} [{run.path.name}]"
    out = Path(out)
    # A report clpr wrote is derived data: re-rendering it in place is allowed. Anything else
    # at ``out`` is the user's and needs --force.
    replace = force or _is_report(out)
    table = tables.results_table(runs)
    markdown = f"# {title}\n\n" + tables.to_markdown(table)
    for run in runs:
        markdown += f"\n## {run.label} — {run.backbone}\n\n" + tables.matrix_markdown(run)
    markdown += "\n![recall matrices](heatmaps.png)\n\n![recall curves](curves.png)\n"
    heat, curves = figures.heatmaps_png(runs), figures.curves_png(runs)
    within = [(r.label, RunFolder(r.path).curve()) for r in runs]
    within = [(label, rows) for label, rows in within if rows]
    learning = figures.learning_curves_png(within) if within else None
    if learning is not None:
        markdown += "\n![learning curves within the steps](learning-curves.png)\n"
    retrieval = _retrieval_figures(runs)
    for name, file, _, views in retrieval:
        markdown += f"\n## Retrieval after the last step: {name}\n\n![{name}]({file})\n"
        markdown += "".join(f"\n![worst matches]({v})\n" for v, _ in views)
    with staging_dir(out, force=replace) as tmp:
        for _, file, png, views in retrieval:
            (tmp / file).write_bytes(png)
            for view, view_png in views:
                (tmp / view).write_bytes(view_png)
        (tmp / "results.md").write_text(markdown)
        (tmp / "results.csv").write_text(tables.to_csv(table))
        (tmp / "heatmaps.png").write_bytes(heat)
        (tmp / "curves.png").write_bytes(curves)
        if learning is not None:
            (tmp / "learning-curves.png").write_bytes(learning)
        sections = [(name, png, [v for _, v in views]) for name, _, png, views in retrieval]
        (tmp / "report.html").write_text(
            html.report_html(title, table, heat, curves, retrieval=sections, learning=learning)
        )
    return table, runs
