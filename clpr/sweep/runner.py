"""``run_sweep``: run the cells not finished yet, then render the tables. Re-running a sweep
skips finished cells and continues interrupted ones from their last checkpoint (the same result
as an uninterrupted run), so an interrupted sweep just continues."""

from __future__ import annotations

import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from typing import Callable

import yaml

from clpr.errors import ClprError
from clpr.io.atomic import write_bytes, write_text
from clpr.io.lock import FolderLock
from clpr.protocol import load_protocol, prepared_folder
from clpr.report.figures import heatmaps_png
from clpr.report.runner import write_report
from clpr.report.tables import to_markdown
from clpr.results import seeds
from clpr.results.ledger import Ledger
from clpr.results.spec import SweepSpec
from clpr.run import RunFolder
from clpr.run.step_store import StepStore
from clpr.sweep.cells import (
    Cell,
    build_cells,
    can_start,
    is_run_folder,
    refuse_changed_cells,
    run_cell,
    state,
    steps_text,
    what_it_takes,
)
from clpr.sweep.recorded import (
    SweepLedger,
    ledger_cell,
    other_step_one,
    refused_start,
    stale,
    step_one_hash,
    step_one_trainer,
    steps_missing,
)
from clpr.sweep.selection import CellSelection


def _prepared(spec: SweepSpec, cells: list[Cell]) -> str:
    protocol = load_protocol(spec.protocol)
    return str(prepared_folder(protocol, spec.prepared, cells[0].config.prepared))


def _training_seconds(folder: Path) -> float | None:
    """A finished cell's measured training time (scalars.csv: seconds per epoch)."""
    per_step = RunFolder(folder).train_seconds_per_step()
    return sum(per_step.values()) if per_step else None


def progress_line(
    cells: list[Cell], running: set[str], jobs: int = 1, recorded: frozenset[str] = frozenset()
) -> str:
    """``done / running / left`` and the time left, estimated from finished cells' training
    times (cells that train their own step 1 and cells that take one apart; cells that take
    every step train nothing). ``recorded``: cells skipped as recorded in the ledger,
    done though their folders are not on this machine."""
    # a recorded cell training its first steps again for others is running, not done
    states = {c.name: "done" if c.name in recorded and c.name not in running else state(c)
              for c in cells}  # fmt: skip
    finished: dict[bool, list[float]] = {True: [], False: []}
    left, unfinished, spent = [], [], []
    for c in cells:
        if states[c.name] == "done":
            seconds = None if c.name in recorded else _training_seconds(c.folder)
            if seconds is not None and not c.takes_every_step:
                finished[c.source is None].append(seconds)
            continue
        if c.name not in running:
            left.append(c.source is None)
        if c.takes_every_step:  # evaluations only: not training time
            continue
        # a running or interrupted cell: what it trained already is off its estimate
        unfinished.append(c.source is None)
        partial = states[c.name] == "partial"
        spent.append((_training_seconds(c.folder) or 0.0) if partial else 0.0)
    estimate = seeds.estimate_left_s(finished, unfinished, spent)
    if estimate is not None:
        estimate /= max(1, jobs)
    done = sum(v == "done" for v in states.values())
    measured = sum(map(len, finished.values()))
    counts = f"[sweep] {done} done, {len(running)} running or queued, {len(left)} left"
    if estimate is None:
        return f"{counts}; time left estimated once a cell has finished"
    return (
        f"{counts}; about {seeds.format_duration(estimate)} of training left "
        f"(from {measured} finished cells)"
    )


def refuse_foreign_folders(batch: list[Cell]) -> None:
    """An interrupted cell is continued; a folder clpr did not make is refused, not written."""
    for cell in batch:
        if cell.folder.exists() and not is_run_folder(cell.folder):
            raise ClprError(f"{cell.folder} exists and is not a clpr run folder; move it away")


def worker_devices(jobs: int, devices: list[str] | None, per_cell: int = 1) -> list[str]:
    """What each of ``jobs`` workers sees (``CUDA_VISIBLE_DEVICES``): worker i gets the i-th
    ``per_cell`` devices (a data-parallel cell's processes one each); fewer devices than
    workers need are shared round-robin; none: nothing is set (every worker sees what the sweep
    sees)."""
    if not devices:
        return []
    bad = [d for d in devices if not d.strip().isdigit()]
    if bad:
        raise ClprError(f"--devices: '{bad[0]}' is not a GPU index (e.g. --devices 0,1,2,3)")
    devices = [d.strip() for d in devices]
    pick = [[devices[(i * per_cell + k) % len(devices)] for k in range(per_cell)]
            for i in range(max(jobs, 1))]  # fmt: skip
    return [",".join(p) for p in pick]


def visible_gpus() -> list[str]:
    """The GPUs torch sees here ([] on a CPU machine): the default of ``--devices``."""
    import torch

    return [str(i) for i in range(torch.cuda.device_count())] if torch.cuda.is_available() else []


def _own_device(queue) -> None:
    """A worker's initializer: take one device of the plan, before CUDA starts in this process."""
    os.environ["CUDA_VISIBLE_DEVICES"] = queue.get(timeout=60)


def _run_all(
    batch: list[Cell], spec, prepared, jobs: int, echo, progress=None, *, threads: int = 0,
    finished=None, devices: list[str] | None = None, starting=None, store: str | None = None,
) -> None:  # fmt: skip
    """``finished(cell)``: called as each cell ends (its record goes to the ledger at once).
    ``devices``: one GPU per worker (``worker_devices``). ``starting(cell)``: called before a
    cell starts (it may refuse). ``store``: the store of trained steps every cell uses."""
    if not batch:
        return
    progress = progress or (lambda running: None)
    finished = finished or (lambda cell: None)
    starting = starting or (lambda cell: None)
    refuse_foreign_folders(batch)
    processes = spec.resources.processes
    plan = worker_devices(jobs, devices, processes)
    if jobs <= 1:
        if plan:  # this process: no CUDA has started in the sweep's own process
            os.environ["CUDA_VISIBLE_DEVICES"] = plan[0]
        for cell in batch:
            starting(cell)
            progress({cell.name})
            echo(f"[sweep] {cell.name}: running")
            run_cell(cell.config.model_dump(), cell.protocol, prepared, str(cell.folder), threads,
                     True, processes=processes, until_step=cell.until_step,
                     store=store)  # fmt: skip
            echo(f"[sweep] {cell.name}: done")
            finished(cell)
        return
    threads = threads or max(1, (os.cpu_count() or 1) // jobs)
    pending, running = list(batch), {}
    # spawn, not fork: forking a process that has run torch threads can deadlock
    context = get_context("spawn")
    owned = {}
    if plan:
        queue = context.Queue()
        for device in plan:
            queue.put(device)
        owned = {"initializer": _own_device, "initargs": (queue,)}
        echo(f"[sweep] workers' GPUs: {', '.join(plan)}")
    refused = None  # a cell starting refused: no cell starts after it, the running ones end
    with ProcessPoolExecutor(jobs, mp_context=context, **owned) as pool:
        while pending or running:
            # a cell that takes a step 1 starts once that step's checkpoint is on disk, not
            # when its source's whole cell is done: the workers stay busy
            for cell in [c for c in pending if can_start(c)][: jobs - len(running)]:
                refused = refused_start(starting, cell, len(running), echo)
                if refused is not None:
                    pending = []
                    break
                config = cell.config.model_dump()
                args = (config, cell.protocol, prepared, str(cell.folder), threads, False)
                own = {"parent": os.getpid(), "processes": processes,
                       "until_step": cell.until_step, "store": store}  # fmt: skip
                running[pool.submit(run_cell, *args, **own)] = cell
                pending.remove(cell)
                echo(f"[sweep] {cell.name}: running in a worker")
                progress({c.name for c in running.values()})
            if not running:
                if refused is not None:
                    raise refused
                cell = pending[0]
                raise ClprError(
                    f"[sweep] {cell.name}: {what_it_takes(cell)} of {cell.source.folder}, which "
                    f"it takes, was not trained; run the sweep again"
                )
            ended, _ = wait(list(running), timeout=STEP_ONE_POLL_S, return_when=FIRST_COMPLETED)
            for future in ended:
                cell = running.pop(future)
                future.result()
                echo(f"[sweep] {cell.name}: done")
                finished(cell)
                progress({c.name for c in running.values()})
    if refused is not None:
        raise refused


STEP_ONE_POLL_S = 15.0


def _after(cell: Cell) -> str:
    if cell.source is None:
        return ""
    if cell.takes_every_step:
        return f"   # after {cell.source.folder} has finished"
    return f"   # after {cell.source.folder} has {steps_text(cell.shared_steps)}"


def commands(spec: SweepSpec, out: Path, sweep_file: Path) -> list[str]:
    """One ``clpr train`` command per cell for a cluster scheduler, each after the cell it takes
    steps from (from the store)."""
    lines = []
    store = step_store_of(spec, out)
    with_store = f" --store {store.root}" if store is not None else ""
    for cell in build_cells(spec, out):
        if cell.reused:
            continue
        cfg = out / ".configs" / f"{cell.name.replace('/', '__')}.yaml"
        lines.append(f"clpr train --config {cfg} --out {cell.folder}{with_store}" + _after(cell))
    return lines


def step_store_of(spec: SweepSpec, out: Path) -> StepStore | None:
    """The store of trained steps a sweep in ``out`` uses: ``steps`` beside the sweep folders
    (one store for every sweep there, so that Tables IV and V take Table II's steps); none for
    a sweep that shares no steps (``share_initial: false``)."""
    if not spec.share_initial:
        return None
    root = Path(out).parent / "steps"
    if root.resolve() == Path(out).resolve():
        raise ClprError(f"{out}: a sweep folder cannot be the store of trained steps; rename it")
    return StepStore(root)


def write_cell_configs(spec: SweepSpec, out: Path) -> None:
    for cell in build_cells(spec, out):
        if cell.reused:
            continue
        cfg = out / ".configs" / f"{cell.name.replace('/', '__')}.yaml"
        write_text(cfg, yaml.safe_dump(cell.config.model_dump(), sort_keys=False))


def run_sweep(
    spec: SweepSpec,
    out: Path,
    jobs: int = 1,
    echo: Callable[[str], None] = print,
    render_only: bool = False,
    threads: int = 0,
    *,
    ledger: Path | None = None,
    rerun: bool = False,
    rerun_elsewhere: bool = False,
    report: bool = True,
    devices: list[str] | None = None,
    executor: str = "local",
    ray_address: str | None = None,
    only: CellSelection | None = None,
) -> dict[str, str]:
    """``ledger``: the results ledger (``clpr.results.ledger``) that finished cells are recorded
    in and recorded cells are skipped from (``rerun``: trained again all the same;
    ``rerun_elsewhere``: those recorded on another machine, ``SweepLedger``). ``report``:
    also the HTML report with every finished cell's retrieval maps (seconds per cell).
    ``devices``: the GPUs the workers get, one each (``worker_devices``). ``executor``:
    ``local`` (``jobs`` worker processes here) or ``ray`` (tasks of the Ray cluster at
    ``ray_address``, or a local one; ``clpr.sweep.ray_executor``). ``only``: the backbones
    and seeds this process runs (the ledger still names the whole sweep)."""
    if executor not in ("local", "ray"):
        raise ClprError(f"--executor: '{executor}' is not local or ray")
    out = Path(out)
    cells = build_cells(spec if only is None else only.narrowed(spec), out)
    refuse_changed_cells(spec, cells)
    prepared = _prepared(spec, cells)
    book = None
    if ledger is not None:
        book = SweepLedger(Ledger(ledger), spec, Path(prepared), rerun_elsewhere)
    out.mkdir(parents=True, exist_ok=True)
    with FolderLock(out, "sweep folder"):  # one sweep process per folder
        dump = yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False)
        write_text(out / "sweep.yaml", dump)
        if book is not None and not render_only:
            book.write_spec()
        if not render_only:
            store = _seeded_store(spec, cells, out, echo)
            run = (_pool(jobs, threads, devices, store) if executor == "local"
                   else _ray(out, ray_address, store))  # fmt: skip
            _run_cells(spec, cells, prepared, echo, run=run, jobs=jobs, book=book, rerun=rerun)
        return render(spec, cells, out, book, report)


def when_needed(todo: list[Cell], forced: set[str]) -> list[Cell]:
    """``todo`` with each of the ``forced`` cells (recorded cells that run again only for others,
    whose steps the others take) moved to just before the first cell that takes them: a sweep
    ordered by rows keeps its first rows first."""
    out = [c for c in todo if c.name not in forced]
    for source in (c for c in todo if c.name in forced):
        needs = [i for i, c in enumerate(out) if c.source is source]
        out.insert(min(needs, default=len(out)), source)
    return out


def _seeded_store(spec: SweepSpec, cells: list[Cell], out: Path, echo) -> str | None:
    """The sweep's store of trained steps (its path), with the steps of this sweep's folders and
    of the folders it reuses that it lacked (``clpr.sweep.store_seeding``)."""
    from clpr.sweep.store_seeding import keep_steps_of, run_folders

    store = step_store_of(spec, out)
    if store is None:
        return None
    folders = [c.folder for c in cells if c.folder.is_dir()]
    added = keep_steps_of(store, run_folders([*folders, *map(Path, spec.reuse_from)]))
    if added:
        echo(f"[sweep] {added} trained steps of existing run folders kept in {store.root}")
    return str(store.root)


def _pool(jobs: int, threads: int, devices, store: str | None):
    """Cells run by this process's worker pool (``jobs`` workers)."""

    def run(batch, spec, prepared, echo, progress, finished, *, starting=None) -> None:
        _run_all(batch, spec, prepared, jobs, echo, progress, threads=threads, finished=finished,
                 devices=devices, starting=starting, store=store)  # fmt: skip

    return run


def _ray(out: Path, address: str | None, store: str | None):
    """Cells run as tasks of a Ray cluster."""

    def run(batch, spec, prepared, echo, progress, finished, *, starting=None) -> None:
        from clpr.sweep.ray_executor import run_on_ray

        refuse_foreign_folders(batch)
        run_on_ray(batch, spec, prepared, out, echo=echo, finished=finished, starting=starting,
                   address=address, store=store)  # fmt: skip

    return run


def _run_cells(spec, cells, prepared, echo, *, run, jobs, book, rerun) -> None:
    """``run(batch, spec, prepared, echo, progress, finished)``: the executor; ``jobs``: how many
    cells it runs at once, for the time-left estimate."""
    states = {c.name: state(c) for c in cells}
    hashes: dict[str, str] = {}  # step-1 weights by folder: each checkpoint read once
    skipped = _skipped(cells, states, book, rerun, echo, hashes)
    retrained = _train_missing_steps(cells, skipped, echo)

    def finished(cell: Cell) -> None:
        if cell.until_step is not None:  # recorded already; its step 1 is compared below (stale)
            return
        if book is not None:
            echo(f"[sweep] {cell.name}: recorded -> {book.put(cell)}")

    def progress(running: set[str]) -> None:
        echo(progress_line(cells, running, jobs, frozenset(skipped)))

    if book is not None:  # before the long part: a sweep spread over sessions has them now
        for cell in cells:  # finished here before the ledger knew it, or reused from elsewhere
            if states[cell.name] == "done" and book.recorded(cell) is None:
                finished(cell)
    todo = [c for c in cells if c.until_step is not None or
            (states[c.name] != "done" and c.name not in skipped)]  # fmt: skip
    todo = when_needed(todo, retrained | {c.name for c in todo if c.until_step is not None})
    replaced = {c.name: book.recorded(c) for c in cells if c.name in retrained}
    recorded = {c.name: book.recorded(c) for c in cells if c.name in skipped} if book else {}

    def starting(cell: Cell) -> None:
        other_step_one(cell, cells, skipped, recorded, hashes)

    run(todo, spec, prepared, echo, progress, finished, starting=starting)
    if book is not None:
        again = _to_run_again(cells, skipped, recorded, hashes, replaced=replaced, book=book,
                              echo=echo)
        run(again, spec, prepared, echo, progress, finished)


def _skipped(cells, states, book, rerun: bool, echo, hashes: dict) -> set[str]:
    """The cells not trained now: recorded in the ledger (this sweep's record, or another
    sweep's that pairs here, copied); each said in one line, as are cells finished or reused."""
    skipped: set[str] = set()

    def step_one_here(cell: Cell):
        folder = step_one_trainer(cell).folder
        return lambda: step_one_hash(folder, hashes) if RunFolder(folder).has_step(1) else None

    for cell in cells:
        if cell.reused:
            echo(f"[sweep] {cell.name}: reused from {cell.folder}")
        elif states[cell.name] == "done":
            echo(f"[sweep] {cell.name}: finished earlier, skipped")
        elif book is not None and not rerun and book.recorded(cell) is not None:
            skipped.add(cell.name)
            echo(f"[sweep] {cell.name}: recorded in the ledger ({book.path(cell)}), skipped")
        elif book is not None and not rerun and (
            copy := book.adopt(cell, step_one_here(cell))
        ) is not None:
            skipped.add(cell.name)
            echo(f"[sweep] {cell.name}: recorded in the ledger by another sweep "
                 f"({copy.notes['copied_from']}), copied to {book.path(cell)}, skipped")
        elif book is not None and cell.name in book.unpaired:
            echo(f"[sweep] {cell.name}: {book.unpaired[cell.name]}: not copied, runs here")
    return skipped


def _to_run_again(cells, skipped, recorded, hashes, *, replaced, book, echo) -> list[Cell]:
    """Recorded cells whose weights are gone now that their steps trained again here: on other
    step-1 weights (``stale``), or having taken every step of a cell that ran again to other
    results (``retaken``); each said in one line."""
    again = stale(cells, skipped, recorded, hashes)
    for cell in again:
        cell.until_step = None  # a step-1 trainer whose own record continued from other weights
        echo(f"[sweep] {cell.name}: runs again: its record continued from other step-1 weights "
             f"than {step_one_trainer(cell).name} trained here")  # fmt: skip
    for cell in retaken(cells, skipped, replaced, book):
        if cell.name not in {c.name for c in again}:
            again.append(cell)
            echo(f"[sweep] {cell.name}: runs again: {cell.source.name}, whose every step it "
                 f"takes, trained here to other results than the record it took them from")
    return again


def _train_missing_steps(cells: list[Cell], skipped: set[str], echo) -> set[str]:
    """A recorded source whose steps a cell to run takes, and which are not on this machine,
    trains them again: the first steps only (``until_step``; its record stands), or every step
    (it runs again, recorded again; its name leaves ``skipped``). Until nothing changes: a
    source that trains again may need its own source's steps. The names run again in full."""
    retrained: set[str] = set()
    changed = True
    while changed:
        changed = False
        for cell in cells:
            n, source = steps_missing(cell, skipped), cell.source
            if n and n >= source.total_steps:
                skipped.discard(source.name)
                retrained.add(source.name)
                source.until_step, changed = None, True
                echo(f"[sweep] {source.name}: runs again: {cell.name} takes its steps, "
                     f"which are not on this machine")  # fmt: skip
            elif n and (source.until_step or 0) < n:
                source.until_step, changed = n, True
                echo(f"[sweep] {source.name}: trains its {steps_text(n)} again: {cell.name} "
                     f"needs it, and it is not on this machine")  # fmt: skip
    return retrained


def retaken(cells, skipped: set[str], replaced: dict, book) -> list[Cell]:
    """Recorded cells that took every step of a cell which ran again here (``replaced``: its
    record before) and now has another record: their evaluations were of weights that are gone
    (another CPU gives other bits)."""
    out = []
    for cell in cells:
        source = cell.source
        if cell.name not in skipped or not cell.takes_every_step or source.name not in replaced:
            continue
        before, now = replaced[source.name], book.recorded(source)
        if before is None or now is None or before.produced != now.produced:
            out.append(cell)
    return out


def render(
    spec: SweepSpec, cells: list[Cell], out: Path, book=None, report: bool = True
) -> dict[str, str]:
    """The tables from the cells' records (the ledger's, or made from the finished run folders
    here), the mean heat-maps, and the report of the run folders on this machine."""
    from clpr.results.collect import record_of_run
    from clpr.results.floor import floors_under
    from clpr.results.render import render as render_records

    records, finished, titles = [], [], []
    for cell in cells:
        local = state(cell) == "done"
        record = book.recorded(cell) if book is not None else None
        if record is None and local:
            record = record_of_run(cell.folder, ledger_cell(spec, cell))
        if record is not None:
            where = str(book.path(cell)) if book is not None else str(cell.folder)
            records.append((where, record))
        if local:
            finished.append(cell.folder)
            titles.append(cell.method.title())  # rows with overrides share a method name
    floors = floors_under(book.ledger.root) if book is not None else None
    result = render_records(spec, records, floors)
    if result.means:  # with several seeds: the per-seed mean recall matrix of every cell
        write_bytes(out / "heatmaps-mean.png", heatmaps_png(result.means))
    rendered = {}
    for name in spec.tables:  # the tables the records' rendering built (clpr.results.render)
        md, csv_text = result.tables[name]
        if name == "methods" and result.verdicts:
            md += "\n" + result.claims
        if result.means and name == "methods":
            md += "\n![recall matrices, mean over seeds](heatmaps-mean.png)\n"
        write_text(out / f"table-{name}.md", f"# {spec.name}: {name}\n\n" + md)
        write_text(out / f"table-{name}.csv", csv_text)
        rendered[name] = md
    if finished and report:  # per-environment final recall of every finished cell, maps, HTML
        table, _ = write_report(finished, out / "report", title=spec.name, labels=titles)
        rendered["final recall per environment"] = to_markdown(table)
    return rendered
