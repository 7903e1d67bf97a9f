"""``write_report``: the one place the report touches files. The folder is built under a
temporary name and moved into place complete (no half-written report)."""

from __future__ import annotations

from pathlib import Path

from clpr.errors import ClprError
from clpr.io.atomic import staging_dir
from clpr.report import figures, html, tables
from clpr.report.summary import RunSummary, load_run

FILES = ("results.md", "results.csv", "heatmaps.png", "curves.png", "report.html")


def _is_report(folder: Path) -> bool:
    return (
        folder.is_dir()
        and (folder / "report.html").is_file()
        and all(p.name in FILES for p in folder.iterdir())
    )


def write_report(
    run_dirs: list[Path], out: Path, title: str = "clpr report", force: bool = False
) -> tuple[tables.Table, list[RunSummary]]:
    if not run_dirs:
        raise ClprError("report: give at least one run folder")
    runs = [load_run(Path(d)) for d in run_dirs]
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
    with staging_dir(out, force=replace) as tmp:
        (tmp / "results.md").write_text(markdown)
        (tmp / "results.csv").write_text(tables.to_csv(table))
        (tmp / "heatmaps.png").write_bytes(heat)
        (tmp / "curves.png").write_bytes(curves)
        (tmp / "report.html").write_text(html.report_html(title, table, heat, curves))
    return table, runs
