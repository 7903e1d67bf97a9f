"""``clpr sweep --executor ray``: the sweep's cells as tasks of a Ray cluster.

The same cells, resume rule and tables as the local worker pool; Ray schedules them on whatever
the cluster holds (``ray start --head`` on one machine, ``ray start --address …`` on more, or
a cluster's address with ``--ray-address``). What it keeps from the local pool:

* sources first: a cell that takes a step 1 is submitted once its source's step-1 checkpoint
  is on disk, so it starts as soon as step 1 exists, not when its source's whole cell is done,
  and the sweep fails at once if the source ended before step 1;
* the ledger's step-1 guard: ``starting(cell)`` runs in this process before each cell is
  submitted, as before each cell of the local pool (it refuses a step 1 whose weights are not
  the ones the recorded cells of it continued from);
* a cell stopped (by the scheduler, a crash, a kill) continues from its last epoch when the sweep
  is submitted again (``run_cell`` resumes a folder with a checkpoint);
* each cell asks for the sweep file's ``resources`` (CPUs: also its torch threads, GPUs, memory)
  and writes its output to ``<sweep folder>/logs/<cell>.log``.

Ray is an optional dependency (``pip install 'clpr[cluster]'``); the run folders must be on a
file system every node sees (the sweep folder, the prepared data).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from clpr.errors import ClprError
from clpr.sweep.cells import Cell, can_start, run_cell, what_it_takes
from clpr.sweep.recorded import refused_start

POLL_S = 2.0


def _ray():
    try:
        import ray
    except ImportError:
        raise ClprError(
            "--executor ray needs Ray: pip install 'clpr[cluster]' (or pip install ray)"
        ) from None
    return ray


def log_path(out: Path, cell: Cell) -> Path:
    return Path(out) / "logs" / f"{cell.name.replace('/', '__')}.log"


def _cell_task(config, protocol, prepared, folder, threads, log, *, processes=1, until_step=None,
               store=None):  # fmt: skip
    """One cell in a Ray worker, its output in its log."""
    Path(log).parent.mkdir(parents=True, exist_ok=True)
    with open(log, "a") as handle, contextlib.redirect_stdout(handle):
        with contextlib.redirect_stderr(handle):
            return run_cell(config, protocol, prepared, folder, threads, False,
                            processes=processes, until_step=until_step,
                            store=store)  # fmt: skip


def run_on_ray(batch: list[Cell], spec, prepared: str, out: Path, *, echo, finished,
               starting=None, address: str | None = None,
               store: str | None = None) -> None:  # fmt: skip
    """Submit every cell of ``batch`` (one that takes steps once its source has them, after
    ``starting(cell)``) and record each as it finishes (``finished(cell)``)."""
    if not batch:
        return
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, log_to_driver=False, include_dashboard=False)
    try:
        _Submitter(ray, spec, prepared, out, echo, starting, store=store).run(batch, finished)
    finally:
        if started:
            ray.shutdown()


class _Submitter:
    """Submits cells as they become ready and collects them as they end."""

    def __init__(self, ray, spec, prepared, out, echo, starting, *, store=None) -> None:
        self.ray, self.spec, self.prepared, self.out, self.echo = ray, spec, prepared, out, echo
        self.store = store  # the store of trained steps every cell uses
        self.starting = starting or (lambda cell: None)
        res = spec.resources
        options = {"num_cpus": res.cpus, "num_gpus": res.gpus, "max_retries": 0}
        if res.gpus and res.processes > res.gpus:  # data parallel on GPUs: one GPU per process
            options["num_gpus"] = res.processes
        if res.memory_gb:
            options["memory"] = int(res.memory_gb * 2**30)
        self.task = ray.remote(_cell_task).options(**options)
        self.threads = max(1, int(res.cpus))
        self.running: dict = {}  # task -> cell

    def run(self, batch: list[Cell], finished) -> None:
        waiting = list(batch)  # the file's order: a source comes before the cells it serves
        waited = {c.name for c in batch if not can_start(c)}  # named when submitted
        refused = None
        while waiting or self.running:
            for cell in [c for c in waiting if can_start(c)]:
                refused = refused_start(self.starting, cell, len(self.running), self.echo)
                if refused is not None:
                    waiting = []
                    break
                self._submit(cell, waited=cell.name in waited)
                waiting.remove(cell)
            self._refuse_orphans(waiting)
            timeout = POLL_S if waiting else None
            done, _ = self.ray.wait(list(self.running), num_returns=1, timeout=timeout)
            for ref in done:
                cell = self.running.pop(ref)
                self._result(ref, cell)
                self.echo(f"[sweep] {cell.name}: done")
                finished(cell)
        if refused is not None:
            raise refused

    def _submit(self, cell: Cell, waited: bool) -> None:
        args = (cell.config.model_dump(), cell.protocol, self.prepared, str(cell.folder),
                self.threads, str(log_path(self.out, cell)))  # fmt: skip
        ref = self.task.remote(*args, processes=self.spec.resources.processes,
                               until_step=cell.until_step, store=self.store)  # fmt: skip
        self.running[ref] = cell
        after = ""
        if waited:
            done = " finished" if cell.takes_every_step else f"'s {what_it_takes(cell)}"
            after = f" (after {cell.source.name}{done})"
        self.echo(f"[sweep] {cell.name}: submitted to Ray{after}")

    def _refuse_orphans(self, waiting: list[Cell]) -> None:
        """A waiting cell whose source is neither running nor waiting, or any when nothing
        runs, will never be ready (every ready cell is submitted before this)."""
        alive = {c.name for c in self.running.values()}
        if alive:
            alive |= {c.name for c in waiting}
        for cell in waiting:
            source = cell.source
            if source.name not in alive:
                raise ClprError(f"{source.folder}: ended without {what_it_takes(cell)}, which "
                                f"{cell.name} starts from; run the sweep again")  # fmt: skip

    def _result(self, ref, cell: Cell) -> None:
        try:
            self.ray.get(ref)
        except Exception as exc:  # a cell's ClprError arrives wrapped by Ray
            cause = getattr(exc, "cause", None) or exc
            log = log_path(self.out, cell)
            raise ClprError(f"[sweep] {cell.name}: {cause} (log: {log})") from None
