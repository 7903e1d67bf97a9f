"""The ``clpr`` command: a thin shell over the library (argument parsing, printing, exit codes)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from clpr import allocator
from clpr.errors import ClprError, print_warnings_as_lines

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Continual LiDAR place recognition (KDF and baselines), CPU first.",
)


def _console() -> Console:
    """The terminal's width on a terminal; in a log or a pipe no line is folded (a path longer
    than 80 columns stays on one line) and tables are not squeezed."""
    terminal = Console()
    return terminal if terminal.is_terminal else Console(soft_wrap=True, width=200)


console = _console()


def echo_plain(message: str) -> None:
    """A progress line printed as it is: ``[sweep]`` is its prefix, not Rich markup."""
    console.print(message, markup=False, highlight=False)


@app.command("list")
def list_components(
    kind: Optional[str] = typer.Argument(None, help="backbones, methods, datasets or protocols"),
) -> None:
    """Show what is registered.  Example: clpr list datasets"""
    from clpr import registry

    kinds = registry.KINDS if kind is None else (kind,)
    for k in kinds:
        if k not in registry.KINDS:
            raise ClprError(f"unknown kind '{k}'; valid: {', '.join(registry.KINDS)}")
    for k in kinds:
        found = registry.names(k)
        console.print(
            f"[bold]{k}[/bold]: {', '.join(found) if found else '(none yet)'}", soft_wrap=True
        )


@app.command()
def synth(
    preset: str = typer.Option("small", help="tiny (tests), small (main job) or full (benchmarks)"),
    out: Optional[Path] = typer.Option(None, help="output root [default: data/synth-PRESET]"),
    seed: int = typer.Option(0, help="world and scan seed; same seed, same bytes"),
    env: Optional[list[str]] = typer.Option(None, help="only these environments (repeatable)"),
    workers: int = typer.Option(2, help="generator processes"),
    force: bool = typer.Option(False, help="replace an existing, different output"),
) -> None:
    """Generate the embedded synthetic benchmark in PointNetVLAD format.

    Example: clpr synth --preset tiny --out data/synth-tiny
    An existing output made with the same preset, seed and generator version is reused.
    """
    from clpr.synth.generate import generate_or_reuse

    out = out or Path("data") / f"synth-{preset}"
    manifest, reused = generate_or_reuse(out, preset, seed, list(env or []) or None, workers, force)
    if reused:
        console.print(f"{out}: already generated (preset {preset}, seed {seed}); reusing it")
        return
    table = Table(title=f"clpr synth --preset {preset} -> {out}")
    table.add_column("environment"), table.add_column("scans", justify="right")
    for name, count in manifest["scans"].items():
        table.add_row(name, str(count))
    console.print(table)


@app.command()
def prepare(
    *,
    dataset: str = typer.Argument(..., help="dataset name (clpr list datasets)"),
    root: Path = typer.Argument(..., help="dataset root"),
    values: Optional[list[str]] = typer.Argument(None, help="more --seq / --env values"),
    out: Optional[Path] = typer.Option(None, help="artifact folder [default: ROOT-prepared]"),
    env: Optional[list[str]] = typer.Option(None, help="only these environments (MulRan)"),
    seq: Optional[list[str]] = typer.Option(None, help="KITTI sequences [default: 00 02 07 08]"),
    add: bool = typer.Option(False, help="add the environments to an existing artifact folder"),
    workers: int = typer.Option(2, min=1, help="processes converting raw scans (MulRan, KITTI)"),
    force: bool = typer.Option(False, help="replace an existing artifact folder / environment"),
    reuse: bool = typer.Option(False, help="keep an existing folder whose artifacts are fresh"),
    preprocess: Optional[str] = typer.Option(None, help="MulRan: clpr (default) or incloud"),
    position: Optional[str] = typer.Option(None, help="KITTI: camera (default) or velodyne"),
    sensors: Optional[list[str]] = typer.Option(None, help="HeLiPR sensors [default: all four]"),
    train_location: Optional[str] = typer.Option(None, help="HeLiPR [default: Roundabout]"),
    test_location: Optional[str] = typer.Option(None, help="HeLiPR [default: Town]"),
    crop_radius: Optional[float] = typer.Option(None, help="Wild-Places, HeLiPR: metres kept"),
    max_range: Optional[float] = typer.Option(None, help="Wild-Places, HeLiPR: range filter, m"),
    ground: Optional[str] = typer.Option(None, help="Wild-Places, HeLiPR: ransac or none"),
    voxel: Optional[float] = typer.Option(None, help="Wild-Places, HeLiPR: first voxel, m"),
) -> None:
    """Build training tuples and evaluation sets (docs/datasets.md). Examples:
    clpr prepare synth data/synth-small; clpr prepare kitti /data/kitti/dataset --seq 00 02 07 08;
    clpr prepare mulran /data/MulRan --env DCC Riverside --out data/real-prepared --add;
    clpr prepare wildplaces /data/Wild-Places; clpr prepare helipr /data/HeLiPR --sensors Ouster"""
    from clpr.data.prepare import PrepareRequest, prepare_dataset

    env, seq = _listed(list(env or []) + list(sensors or []), list(seq or []), values)
    given = dict(preprocess=preprocess, position=position, train_location=train_location,
                 test_location=test_location, crop_radius=crop_radius, max_range=max_range,
                 ground=ground, voxel=voxel)  # fmt: skip
    options = {k: v for k, v in given.items() if v is not None}
    request = PrepareRequest(root, env or None, seq or None, workers, True, options)
    out = out or root.with_name(root.name + "-prepared")
    index, names, reused = prepare_dataset(dataset, request, out, add, force, reuse)
    if reused:
        return console.print(f"{out}: artifacts are up to date with {root}; reusing them")
    _print_prepared(f"clpr prepare {dataset} {root} -> {out}", index, names)


def _listed(env: list[str], seq: list[str], values) -> tuple[list[str], list[str]]:
    """``--seq 00 02 07 08``: click gives --seq the first value, the rest arrive as ``values``."""
    if values:
        _refuse(not (seq or env),
                f"unexpected argument '{values[0]}' (after ROOT come options only)")  # fmt: skip
        (seq if seq else env).extend(values)
    return env, seq


def _print_prepared(title: str, index: dict, names: list[str]) -> None:
    table = Table(title=title)
    for col in ("environment", "train scans", "eval style", "eval queries"):
        table.add_column(col)
    for name in names:
        entry = index["environments"][name]
        table.add_row(name, str(entry.get("train_scans", 0)), entry.get("eval_style", "-"),
                      str(entry.get("eval_queries", 0)))  # fmt: skip
    console.print(table)


@app.command("import-pickles")
def import_pickles(
    *,
    root: Path = typer.Argument(..., help="dataset root the pickles' scan paths live under"),
    env: str = typer.Option(..., help="environment name to give the artifacts"),
    family: str = typer.Option(..., help="oxford (also In-house), mulran or kitti thresholds"),
    out: Path = typer.Option(..., help="artifact folder"),
    train: Optional[Path] = typer.Option(None, help="InCloud/PointNetVLAD training pickle"),
    database: Optional[Path] = typer.Option(None, help="*_evaluation_database.pickle"),
    query: Optional[Path] = typer.Option(None, help="*_evaluation_query.pickle (multi-session)"),
    force: bool = typer.Option(False, help="replace an existing artifact folder"),
) -> None:
    """Convert InCloud / PointNetVLAD pickles into clpr artifacts (paths re-rooted onto ROOT)."""
    from clpr.data.legacy_pickles import import_pickles as convert

    ts, es = convert(root, env, family, out, train, database, query=query, force=force)
    console.print(f"{out}: {len(ts) if ts else 0} training tuples, {es.num_queries()} queries")


def _results_table(title: str, rows) -> Table:
    """Per-environment results (``EnvironmentResult``s) as a console table."""
    table = Table(title=title)
    for col in ("environment", "style", "R@1 %", "R@1% %", "queries", "db size"):
        table.add_column(col, justify="right")
    for r in rows:
        one_pct = "–" if r.recall_at_1pct != r.recall_at_1pct else f"{r.recall_at_1pct:.1f}"
        table.add_row(
            r.env,
            r.style,
            f"{r.recall_at_1:.1f}",
            one_pct,
            str(r.num_queries),
            f"{r.database_size:.0f}",
        )
    return table


def _benchmark_table(rows) -> Table:
    """A benchmark's own metrics (``clpr.eval.benchmark_runner``'s results), beside clpr's."""
    names = list(dict.fromkeys(k for r in rows for k in r.metrics))
    table = Table(title="the benchmarks' own evaluation (their definitions)")
    for col in ("benchmark", "evaluation", *names):
        table.add_column(col, justify="right")
    for r in rows:
        cells = [r.metrics.get(k) for k in names]
        table.add_row(r.benchmark, r.evaluation, *[
            "–" if v is None else f"{v:.1f}" if isinstance(v, float) else str(v) for v in cells
        ])  # fmt: skip
    return table


@app.command()
def baseline(
    prepared: Path = typer.Argument(..., help="artifact folder from clpr prepare"),
    descriptor: str = typer.Option(
        "ring_height",
        help="ring_height, random or untrained:<backbone> (a randomly initialised network)",
    ),
    root: Optional[Path] = typer.Option(None, help="dataset root [default: recorded one]"),
    record: Optional[Path] = typer.Option(
        None, help="results folder: record the floor there (floors/), read by `clpr results`"
    ),
) -> None:
    """Recall of a training-free descriptor on every environment (the difficulty floor).
    With --record results, a step of a recorded run on this data counts as levelled off only
    when its own environment ends above this floor."""
    from clpr.eval.baselines import evaluate_baseline

    extra: list = []
    rows = evaluate_baseline(prepared, descriptor, root, extra)
    console.print(_results_table(f"{descriptor} descriptor on {prepared}", rows))
    if extra:
        console.print(_benchmark_table(extra))
    if record is not None:
        console.print(f"floor recorded: {_record_floor(prepared, descriptor, rows, record)}")


def _record_floor(prepared: Path, descriptor: str, rows, results: Path) -> Path:
    import datetime

    from clpr import machine
    from clpr.data.artifacts import read_index
    from clpr.results import floor
    from clpr.results.record import prepared_identity
    from clpr.run.folder import current_versions

    produced = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "git_commit": current_versions()["git_commit"],
        "cpu": machine.cpu_model(),
    }
    found = floor.FloorRecord(prepared_identity(read_index(prepared)), descriptor,
                              {r.env: round(r.recall_at_1, 4) for r in rows}, produced)  # fmt: skip
    return floor.put(found, results)


@app.command()
def train(
    *,
    overrides: Optional[list[str]] = typer.Argument(None, help="config overrides key.sub=value"),
    config: Optional[Path] = typer.Option(None, help="YAML config (partial is fine)"),
    protocol: Optional[str] = typer.Option(None, help="protocol name or YAML path"),
    prepared: Optional[Path] = typer.Option(None, help="artifact folder [default: protocol's]"),
    out: Optional[Path] = typer.Option(None, help="run folder to create"),
    force: bool = typer.Option(False, help="replace an existing run folder"),
    resume: Optional[Path] = typer.Option(None, help="continue this interrupted run folder"),
    extend: Optional[Path] = typer.Option(None, help="a finished run to extend (into --out)"),
    env: Optional[str] = typer.Option(None, help="with --extend: the new environment"),
    until_step: Optional[int] = typer.Option(None, min=1, help="stop after this step (1-based)"),
    store: Optional[Path] = typer.Option(None, help="store of trained steps to take and keep"),
    plan: bool = typer.Option(False, help="print the per-step plan and minutes; train nothing"),
    json_output: bool = typer.Option(False, "--json", help="with --plan: the plan as JSON"),
) -> None:
    """Train a continual protocol and record the recall matrix. Example:
    clpr train --protocol synth-4step --out runs/ft backbone.name=minkloc3d optim.epochs=8
    Extend a finished run: clpr train --extend runs/ft --env suburb --out runs/ft+suburb
    Plan first: clpr train --config C --plan; share trained steps: --store runs/steps"""
    if plan or json_output:
        _refuse(extend or resume or not plan, "--plan plans a new run (a config and overrides); "
                "--json needs --plan")  # fmt: skip
        return _print_plan(config, list(overrides or []), protocol, prepared, json_output)
    if extend is not None:
        _refuse(overrides or config or protocol or resume or until_step or store,
                "--extend continues a run with its own config: give the run, --env, --out and "
                "optionally --prepared")  # fmt: skip
        matrix, cfg, proto, out = _train_extension(extend, env, out, prepared, force)
    elif env is not None:
        raise ClprError("--env names the new environment of --extend; give --extend RUN too")
    elif resume is not None:
        _refuse(overrides or config or protocol or out or force,
                "--resume continues a run with its own config: give only the folder")
        matrix, cfg, proto, out = _train_resumed(resume, prepared, until_step, store)
    else:
        overrides = list(overrides or []) + ([f"protocol={protocol}"] if protocol else [])
        matrix, cfg, proto = _train_new(config, overrides, prepared, out, force,
                                        until_step=until_step, store=store)  # fmt: skip
    _print_trained(matrix, cfg, proto, out, until_step)


def _refuse(condition, message: str) -> None:
    if condition:
        raise ClprError(message)


def _print_trained(matrix, cfg, proto, out: Path, until_step) -> None:
    from clpr.engine.train import stops_early
    from clpr.eval.continual import summary_metrics

    if stops_early(proto, until_step):
        console.print(f"stopped after step {until_step} of {len(proto.steps)}: "
                      f"clpr train --resume {out} continues")  # fmt: skip
        return
    _print_matrix(matrix, cfg, proto, out, summary_metrics)


def _step_store(store: Optional[Path]):
    from clpr.run.step_store import StepStore

    return StepStore(store) if store is not None else None


def _train_extension(extend: Path, env, out, prepared, force: bool):
    from clpr.engine.train import extend_protocol
    from clpr.run import RunFolder

    if env is None or out is None:
        raise ClprError("--extend needs --env NAME (the new environment) and --out RUN_DIR")
    matrix = extend_protocol(extend, env, out, prepared, force)
    return (matrix, *RunFolder(out).definition(), out)


def _train_resumed(resume: Path, prepared, until_step, store):
    from clpr.engine.train import resume_protocol
    from clpr.run import RunFolder

    matrix = resume_protocol(resume, prepared, until_step=until_step, store=_step_store(store))
    return (matrix, *RunFolder(resume).definition(), resume)


def _train_new(config, overrides: list[str], prepared, out, force: bool, *, until_step, store):
    from clpr.config import load_config
    from clpr.engine.train import run_protocol
    from clpr.protocol import load_protocol, prepared_folder

    if out is None:
        raise ClprError("train: --out RUN_DIR is required (or --resume RUN_DIR)")
    cfg = load_config(config, overrides)
    proto = load_protocol(cfg.protocol)
    folder = prepared_folder(proto, prepared, cfg.prepared)
    matrix = run_protocol(cfg, proto, folder, out, force=force, until_step=until_step,
                          store=_step_store(store))  # fmt: skip
    return matrix, cfg, proto


def _print_plan(config, overrides, protocol, prepared, as_json: bool) -> None:
    from clpr.config import load_config
    from clpr.engine import plan as planner
    from clpr.engine.plan_inputs import environment_sizes, probe_costs
    from clpr.methods.base import build_method
    from clpr.protocol import load_protocol, prepared_folder

    cfg = load_config(config, overrides + ([f"protocol={protocol}"] if protocol else []))
    proto = load_protocol(cfg.protocol)
    folder = prepared_folder(proto, prepared, cfg.prepared)
    replays = build_method(cfg.method.name, cfg.method.params).uses_memory()
    steps = planner.plan_protocol(proto, cfg, environment_sizes(proto, folder), replays)
    costs = probe_costs(cfg, proto, folder)
    rows = planner.plan_json(steps, costs)
    if as_json:
        typer.echo(json.dumps({"protocol": proto.name, "method": cfg.method.name,
                               "train_s_per_cloud": costs.train_s,
                               "eval_s_per_cloud": costs.eval_s, "steps": rows}, indent=1))
        return
    table = Table(title=f"plan — {proto.name}, {cfg.method.name}, {cfg.backbone.name} ({folder})")
    for col in ("step", "train", "scans", "memory", "mem/step", "mem/old", "final batch",
                "batch/scans", "epochs", "updates", "minutes", "outside the paper's regime"):
        table.add_column(col)
    for r in rows:
        old = "–" if r["memory_of_old"] is None else f"{r['memory_of_old']:.1%}"
        table.add_row(str(r["step"]), "+".join(r["train"]), str(r["train_scans"]),
                      str(r["memory_clouds"]), f"{r['memory_of_step']:.1%}", old,
                      str(r["final_batch"]), f"{r['final_batch_of_step']:.1%}", str(r["epochs"]),
                      f"{r['updates_fewest']}–{r['updates_most']}",
                      f"{r['minutes']:.1f}–{r['minutes_with_teacher']:.1f}",
                      "; ".join(r["outside_regime"]) or "–")  # fmt: skip
    console.print(table)
    console.print(f"measured here: {1e3 * costs.train_s:.1f} ms per training cloud, "
                  f"{1e3 * costs.eval_s:.1f} ms per evaluated cloud; updates: the batch growing "
                  f"every epoch – never; minutes: without – with a teacher's forward per cloud")


def _print_matrix(matrix, cfg, proto, out, summary_metrics) -> None:
    import numpy as np

    table = Table(title=f"Recall@1 (%) — {proto.name}, {cfg.method.name}, {cfg.backbone.name}")
    table.add_column("step")
    names = proto.evaluated_environments()
    for name in names:
        table.add_column(name, justify="right")
    for t, row in enumerate(matrix):
        table.add_row(str(t + 1), *("" if np.isnan(v) else f"{v:.1f}" for v in row))
    console.print(table)
    trained = [n for n in names if n in proto.trained_environments()]
    metrics = summary_metrics(matrix, names, trained)
    console.print(
        f"mR@1 {metrics['mean_recall_at_1']:.2f}  F {metrics['forgetting']:.2f} "
        f"(over {', '.join(trained)})  -> {out}"
    )


@app.command("eval")
def eval_run(
    *,
    run: Path = typer.Argument(..., help="a finished run folder"),
    prepared: Path = typer.Option(..., help="prepared folder whose environments to evaluate on"),
    env: Optional[list[str]] = typer.Option(None, help="environments [default: all it has]"),
    step: Optional[int] = typer.Option(None, help="the model after this step [default: last]"),
    out: Optional[Path] = typer.Option(None, help="write results: FILE.json and FILE.csv"),
    force: bool = typer.Option(False, help="replace existing result files"),
    device: str = typer.Option("auto", help="auto | cpu | cuda[:N]"),
) -> None:
    """Recall@1 / @1 % of a finished run's model (fused where the method fuses) on any
    prepared environment. Example: clpr eval runs/kdf --prepared data/kitti-prepared"""
    from clpr.place.trained import evaluate_trained

    files = []
    if out is not None:
        files = [out.with_suffix(".json"), out.with_suffix(".csv")]
        existing = [str(f) for f in files if f.exists()]
        if existing and not force:
            raise ClprError(f"{existing[0]} exists; choose another --out or pass --force")
    records: list = []
    extra: list = []
    meta, results = evaluate_trained(
        run, prepared, env, step, device, records=records, benchmarks=extra,
        progress=lambda n: console.print(f"evaluating {n} ..."),
    )  # fmt: skip
    title = f"{meta['method']} / {meta['backbone']} after step {meta['step']} on {prepared}"
    console.print(_results_table(title, results))
    if extra:
        console.print(_benchmark_table(extra))
    if files:
        _write_eval_results(out, meta, (results, extra, records))


def _write_eval_results(out: Path, meta: dict, found: tuple) -> None:
    """FILE.json, FILE.csv and one retrieval map per evaluation set (``found``: results,
    benchmark metrics, retrieval records)."""
    from clpr.io.atomic import atomic_write, write_text
    from clpr.place.trained import results_csv, results_json
    from clpr.report.maps import trajectory_png

    results, extra, records = found
    files = [out.with_suffix(".json"), out.with_suffix(".csv")]
    write_text(files[0], results_json(meta, results, extra))
    write_text(files[1], results_csv(results))
    label = f"{meta['method']}/{meta['backbone']}"
    for record in records:  # where the model is right and wrong, from the same descriptors
        picture = out.with_name(f"{out.stem}.map-{record.meta['set']}.png")
        with atomic_write(picture, "wb") as handle:
            handle.write(trajectory_png([(label, record)]))
    console.print(f"results -> {files[0]}, {files[1]} and {len(records)} retrieval map(s)")


@app.command()
def report(
    runs: list[Path] = typer.Argument(..., help="run folders (one per method/backbone/seed)"),
    out: Optional[Path] = typer.Option(
        None, help="report folder [default: RUN/report for one run]"
    ),
    title: str = typer.Option("clpr report", help="title of the report"),
    force: bool = typer.Option(False, help="replace an existing folder that is not a report"),
) -> None:
    """Tables (console, Markdown, CSV), recall-matrix heat-maps, curves and report.html."""
    from clpr.report.runner import write_report
    from clpr.report.tables import to_rich

    if out is None:
        if len(runs) != 1:
            raise ClprError("report: --out is required for more than one run")
        out = runs[0] / "report"
    table, _ = write_report(runs, out, title, force)
    console.print(to_rich(table, title))
    console.print(f"report -> {out / 'report.html'}")


@app.command()
def sweep(
    *,
    sweep_file: Path = typer.Argument(..., help="sweep YAML (or the name of one in sweeps/)"),
    out: Optional[Path] = typer.Option(None, help="sweep folder [default: runs/sweeps/NAME]"),
    jobs: int = typer.Option(1, help="cells run in parallel worker processes"),
    background: bool = typer.Option(False, help="nice 19 and one torch thread per cell process"),
    devices: Optional[str] = typer.Option(None, help="GPUs, one per worker [default: visible]"),
    executor: str = typer.Option("local", help="local (--jobs processes) | ray (a Ray cluster)"),
    ray_address: Optional[str] = typer.Option(None, help="--executor ray: the cluster to join"),
    prepared: Optional[Path] = typer.Option(None, help="artifact folder [default: the sweep's]"),
    reuse_from: Optional[list[Path]] = typer.Option(None, help="sweep folders to reuse runs of"),
    backbone: Optional[list[str]] = typer.Option(None, help="run only these backbones"),
    seed: Optional[list[int]] = typer.Option(None, help="run only these seeds (repeatable)"),
    row: Optional[list[str]] = typer.Option(None, help="run only these rows (titles, repeatable)"),
    rerun: bool = typer.Option(False, help="train cells recorded in the ledger again"),
    rerun_elsewhere: bool = typer.Option(False, help="train again those recorded on another CPU"),
    render_only: bool = typer.Option(False, help="only render the tables of finished cells"),
    print_commands: bool = typer.Option(False, help="print a `clpr train` per cell and exit"),
) -> None:
    """Run every cell of a sweep not finished yet (re-run to continue), render the tables.

    What the sweep is (its rows, ledger, report, threads) is in its file (docs/sweeps.md); the
    command line says where and how this run goes. --background beside other work: two
    2-thread torch processes on 2 cores were measured to slow a step 80x (OpenMP spin-waits)."""
    from clpr.results.spec import load_sweep
    from clpr.sweep.selection import CellSelection

    spec = load_sweep(sweep_file)
    only = CellSelection(backbones=backbone or None, seeds=seed or None, rows=row or None)
    folder = out or Path("runs") / "sweeps" / spec.name
    given = [*map(Path, spec.reuse_from), *(reuse_from or [])]
    spec.prepared = str(prepared) if prepared is not None else spec.prepared
    spec.reuse_from = spec.reused_folders(folder, given)
    if print_commands:
        return _print_sweep_commands(only.narrowed(spec), folder, sweep_file)
    os.nice(19 if background else 0)  # inherited by the worker processes
    how = {"jobs": jobs, "threads": 1 if background else spec.resources.threads, "rerun": rerun,
           "rerun_elsewhere": rerun_elsewhere, "devices": devices, "executor": executor,
           "ray_address": ray_address}  # fmt: skip
    _run_sweep_command(spec, folder, only, render_only, how)


def _print_sweep_commands(spec, folder: Path, sweep_file: Path) -> None:
    from clpr.sweep.runner import commands, write_cell_configs

    write_cell_configs(spec, folder)
    for line in commands(spec, folder, sweep_file):
        print(line)


def _run_sweep_command(spec, folder: Path, only, render_only: bool, how: dict) -> None:
    from clpr.sweep.runner import run_sweep, visible_gpus

    devices = how.pop("devices")
    gpus = [d for d in devices.split(",") if d.strip()] if devices else visible_gpus()
    rendered = run_sweep(spec, folder, echo=echo_plain, render_only=render_only,
                         ledger=Path(spec.ledger) if spec.ledger else None, report=spec.report,
                         devices=gpus, only=only, **how)  # fmt: skip
    for name, text in rendered.items():
        console.print(f"[bold]{spec.name}: {name}[/]")
        print(text, flush=True)  # Markdown rows unwrapped whatever the width (logs, `| tee`)
    report = f"   report: {folder / 'report' / 'report.html'}" if spec.report else ""
    console.print(f"sweep -> {folder}{report}")


@app.command()
def steps(
    store: Path = typer.Argument(..., help="a store of trained steps (e.g. runs/sweeps/steps)"),
) -> None:
    """What a store of trained steps holds: per entry its step, what it trained, the run that
    trained it and the machine (docs/training.md)."""
    from clpr.run.step_store import StepStore

    if not store.is_dir():
        raise ClprError(f"{store}: not a store of trained steps (no such folder)")
    rows = StepStore(store).summary()
    table = Table(title=f"{store}: {len(rows)} trained steps")
    for col in ("key", "step", "trains", "method", "trained by", "machine", "MB"):
        table.add_column(col)
    for r in rows:
        table.add_row(r["key"][:12], str(r["step"]), "+".join(r["train"] or []), r["method"],
                      str(r["trained_by"]), f"{r['cpu']}, {r['kernels']}",
                      f"{r['bytes'] / 2**20:.1f}")  # fmt: skip
    console.print(table)


@app.command()
def results(
    sources: Optional[list[Path]] = typer.Argument(
        None, help="ledgers (folders of <sweep>/sweep.yaml) or sweep folders [default: results]"
    ),
    out: Optional[Path] = typer.Option(None, help="write results.md, CSVs and heat-maps here"),
    docs: Optional[Path] = typer.Option(None, help="rewrite this page's generated block"),
    check: Optional[Path] = typer.Option(
        None, help="exit 1 if this page's generated block differs from the records"
    ),
) -> None:
    """Tables of the paper's layouts from result records: mean ± std over seeds, paired
    differences to the reference row, the sweep files' claims, mean recall matrices.

    Example: clpr results results --docs docs/results.md"""
    from clpr.results.runner import check_docs, collect, markdown, update_docs, write
    from clpr.sweep.folder_records import records_of_runs

    found = collect(list(sources or [Path("results")]), records_of_runs)
    if check is not None:  # the page's heat-maps lie in img/ beside it
        diff = check_docs(found, check, check.parent / "img")
        if diff:
            print("\n".join(diff[:40]))
            raise typer.Exit(1)
        console.print(f"{check}: current with the records")
        return
    if docs is not None:
        update_docs(found, docs, docs.parent / "img")
        console.print(f"{docs}: generated block rewritten from {len(found)} sweep(s)")
    if out is not None:
        write(found, out)
        console.print(f"results -> {out / 'results.md'}")
    if docs is None and out is None:
        print(markdown(found, "img"), flush=True)


@app.command()
def index(
    *,
    run: Path = typer.Argument(..., help="a finished run folder"),
    scans: list[Path] = typer.Argument(..., help="scan files or folders (.bin, .npy, .pcd)"),
    out: Path = typer.Option(..., help="database file to write (.npz)"),
    positions: Optional[Path] = typer.Option(
        None, help="CSV: scan or timestamp column + northing,easting (or x,y)"
    ),
    step: Optional[int] = typer.Option(None, help="use the model after this step [last]"),
    batch: int = typer.Option(32, min=1, help="clouds per forward pass"),
    device: str = typer.Option("auto", help="auto | cpu | cuda | cuda:N"),
    search: str = typer.Option("exact", help="exact | hnsw (approximate, for large maps)"),
    force: bool = typer.Option(False, help="replace an existing database file"),
) -> None:
    """Build a database of places.  Example: clpr index runs/kdf data/map/*.bin --out map.npz"""
    from tqdm import tqdm

    from clpr.io.atomic import refuse_existing
    from clpr.place import PlaceDatabase, PlaceRecognizer
    from clpr.place.database import check_search
    from clpr.place.files import expand_scans, read_positions

    check_search(search, "--search")  # before describing every scan
    refuse_existing(out, force)
    files = expand_scans(scans)
    where = read_positions(positions, files) if positions else None
    recognizer = PlaceRecognizer.from_run(run, step, device)
    with tqdm(total=len(files), desc="describe", unit="scan", disable=None) as bar:  # tty only
        descriptors = recognizer.describe(files, batch, progress=bar.update)
    names = [str(f) for f in files]
    db = PlaceDatabase(descriptors, where, names, recognizer.meta, search)
    db.save(out)
    console.print(f"{out}: {len(db)} places, {db.dim}-d descriptors ({recognizer.meta['method']}, "
                  f"{recognizer.meta['backbone']}, step {recognizer.meta['step']})")  # fmt: skip


@app.command()
def locate(
    database: Path = typer.Argument(..., help="database file from clpr index"),
    scans: list[Path] = typer.Argument(..., help="query scan files or folders"),
    k: int = typer.Option(5, min=1, help="matches per query"),
    device: str = typer.Option("auto", help="auto | cpu | cuda | cuda:N"),
    ef_search: Optional[int] = typer.Option(
        None, "--ef-search", min=1, help="hnsw databases: query beam width (default: the file's)"
    ),
) -> None:
    """Where am I?  Prints the k nearest database places of each scan with their distances."""
    from clpr.place import PlaceDatabase, PlaceRecognizer
    from clpr.place.files import expand_scans

    db = PlaceDatabase.load(database)
    if ef_search is not None:
        db.ef_search = ef_search
    if "run" not in db.meta:
        raise ClprError(f"{database}: does not name the run that described it")
    recognizer = PlaceRecognizer.from_run(db.meta["run"], db.meta.get("step"), device)
    recognizer.use_database(db)
    beam = "" if db.ef_search is None else f", efSearch {db.ef_search}"
    title = (
        f"clpr locate ({db.meta['run']}, step {db.meta.get('step')}, {db.search_kind} search{beam})"
    )
    table = Table(title=title)
    for col in ("query", "rank", "place", "match", "distance", "position"):
        table.add_column(col)
    for path in expand_scans(scans):
        for rank, m in enumerate(recognizer.query(path, k), start=1):
            where = "-" if m.position is None else f"{m.position[0]:.2f}, {m.position[1]:.2f}"
            query = path.name if rank == 1 else ""
            table.add_row(
                query, str(rank), str(m.index), Path(m.name).name, f"{m.distance:.4f}", where
            )
    console.print(table)


# Options clpr sweep no longer takes: what a sweep is told lives in its sweep file.
RETIRED = {
    "--ledger": "write `ledger: FOLDER` in the sweep file",
    "--no-ledger": "write `ledger: null` in the sweep file",
    "--no-report": "write `report: false` in the sweep file",
    "--threads": "write `resources: {threads: N}` in the sweep file (or use --background)",
}


def _refuse_retired(argv: list[str]) -> None:
    if argv[:1] != ["sweep"]:
        return
    for arg in argv[1:]:
        name = arg.split("=", 1)[0]
        if name in RETIRED:
            raise ClprError(f"clpr sweep {name}: no longer an option; {RETIRED[name]}")


def main() -> None:
    allocator.tune()  # before the first large tensor
    print_warnings_as_lines()
    try:
        _refuse_retired(sys.argv[1:])
        app()
    except ClprError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except OSError as exc:  # a write outside the atomic helpers (e.g. TensorBoard events)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    main()
