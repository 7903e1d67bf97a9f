"""``clpr sweep --executor ray``: the sweep's cells as tasks of a Ray cluster.

The same cells, resume rule and tables as the local worker pool; Ray schedules them on whatever
the cluster holds (``ray start --head`` on one machine, ``ray start --address …`` on more, or
a cluster's address with ``--ray-address``). What it keeps from the local pool:

* leaders first: a cell that shares a step 1 depends on a small task (no CPU of its own) that
  waits until its leader's step-1 checkpoint is on disk, so the cell starts as soon as step 1
  exists, not when its leader's whole cell is done, and fails at once if the leader failed
  before step 1;
* a cell stopped (by the scheduler, a crash, a kill) continues from its last epoch when the sweep
  is submitted again (``run_cell`` resumes a folder with a checkpoint);
* each cell asks for the sweep file's ``resources`` (CPUs: also its torch threads, GPUs, memory)
  and writes its output to ``<sweep folder>/logs/<cell>.log``.

Ray is an optional dependency (``pip install 'clpr[cluster]'``); the run folders must be on a
file system every node sees (the sweep folder, the prepared data).
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

from clpr.errors import ClprError
from clpr.run import RunFolder
from clpr.sweep.cells import Cell, run_cell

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


def _cell_task(config, protocol, prepared, folder, threads, log, *ready, processes=1,
               until_step=None):  # fmt: skip
    """One cell in a Ray worker, its output in its log (``ready``: the leader's step 1, waited
    for by Ray before this starts)."""
    Path(log).parent.mkdir(parents=True, exist_ok=True)
    with open(log, "a") as handle, contextlib.redirect_stdout(handle):
        with contextlib.redirect_stderr(handle):
            return run_cell(config, protocol, prepared, folder, threads, False,
                            processes=processes, until_step=until_step)  # fmt: skip


def _wait_for_step_one(leader_folder: str, leader: list) -> str:
    """Returns once the leader's step-1 checkpoint exists; ``leader``: [the leader's task], whose
    failure (or end without a step 1) ends the wait with an error."""
    import ray

    folder = RunFolder(leader_folder)
    while not folder.has_step(1):
        if leader:
            done, _ = ray.wait(leader, timeout=POLL_S)
            if done and not folder.has_step(1):
                ray.get(done[0])  # raises the leader's error
                raise ClprError(f"{leader_folder}: the leader ended without a step 1")
        else:
            time.sleep(POLL_S)
    return leader_folder


def run_on_ray(batch: list[Cell], spec, prepared: str, out: Path, *, echo, finished,
               address: str | None = None) -> None:  # fmt: skip
    """Submit every cell of ``batch`` (leaders before the cells that share their step 1) and
    record each as it finishes (``finished(cell)``)."""
    if not batch:
        return
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, log_to_driver=False, include_dashboard=False)
    try:
        cells = _submit(ray, batch, spec, prepared, out, echo)
        _collect(ray, cells, out, echo, finished)
    finally:
        if started:
            ray.shutdown()


def _submit(ray, batch, spec, prepared, out, echo) -> dict:
    """{task: cell} of every cell submitted, followers depending on their leader's step 1."""
    res = spec.resources
    options = {"num_cpus": res.cpus, "num_gpus": res.gpus, "max_retries": 0}
    if res.gpus and res.processes > res.gpus:  # data parallel on GPUs: one GPU per process
        options["num_gpus"] = res.processes
    if res.memory_gb:
        options["memory"] = int(res.memory_gb * 2**30)
    task = ray.remote(_cell_task).options(**options)
    wait_task = ray.remote(_wait_for_step_one).options(num_cpus=0, max_retries=0)
    threads = max(1, int(res.cpus))
    submitted, waits = {}, {}
    for cell in batch:  # the file's order: a leader comes before the cells of its step 1
        ready = []
        if cell.leader is not None and not RunFolder(cell.leader.folder).has_step(1):
            if cell.leader.name not in waits:
                leader = [r for r, c in submitted.items() if c.name == cell.leader.name]
                waits[cell.leader.name] = wait_task.remote(str(cell.leader.folder), leader)
            ready = [waits[cell.leader.name]]
        args = (cell.config.model_dump(), cell.protocol, prepared, str(cell.folder), threads,
                str(log_path(out, cell)))  # fmt: skip
        submitted[task.remote(*args, *ready, processes=res.processes,
                              until_step=cell.until_step)] = cell  # fmt: skip
        echo(f"[sweep] {cell.name}: submitted to Ray"
             + (f" (after {cell.leader.name}'s step 1)" if ready else ""))  # fmt: skip
    return submitted


def _collect(ray, submitted: dict, out, echo, finished) -> None:
    pending = list(submitted)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        cell = submitted[done[0]]
        try:
            ray.get(done[0])
        except Exception as exc:  # a cell's ClprError arrives wrapped by Ray
            cause = getattr(exc, "cause", None) or exc
            raise ClprError(f"[sweep] {cell.name}: {cause} (log: {log_path(out, cell)})") from None
        echo(f"[sweep] {cell.name}: done")
        finished(cell)
