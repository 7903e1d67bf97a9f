"""Shared fixtures: a tiny synthetic benchmark (generated once per session) and format writers."""

from __future__ import annotations

import os

# One thread per test process, set before torch loads: `make test` runs two pytest-xdist
# workers on two cores, and the processes a test starts inherit this (two 2-thread torch
# processes on 2 cores were measured to slow a step 80x). Results are exact for any fixed count.
os.environ["OMP_NUM_THREADS"] = os.environ["MKL_NUM_THREADS"] = "1"

import fcntl  # noqa: E402
import tempfile  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

from clpr.data import pointnetvlad as pnv  # noqa: E402

torch.set_num_threads(1)

# The cheapest continual protocols, for tests that only need "a protocol with two steps".
TINY_2STEP = str(Path(__file__).parent / "protocols" / "tiny-2step.yaml")
TINY_JOINT = str(Path(__file__).parent / "protocols" / "tiny-joint.yaml")
TINY_3STEP = str(Path(__file__).parent / "protocols" / "tiny-3step.yaml")
# What the engine's free-memory check sees in tests: an idle CI machine's (24 GB), not whatever
# the host has free at the moment (a sweep beside the suite made a batch.max=256 test warn, and
# the suite turns warnings into errors). tests/test_footprint.py checks the real reading.
TEST_FREE_BYTES = 20 * 2**30


@pytest.fixture(autouse=True)
def _fixed_free_memory(request, monkeypatch):
    if request.module.__name__.rsplit(".", 1)[-1] != "test_footprint":
        monkeypatch.setattr("clpr.engine.footprint.available_bytes", lambda device: TEST_FREE_BYTES)


def _shared_dir(tmp_path_factory) -> Path:
    """A folder every xdist worker of this session sees (the session's own one without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextmanager
def _flock(path: Path, mode: int):
    with open(path, "a+") as handle:
        fcntl.flock(handle.fileno(), mode)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Tests marked ``two_cores`` (they keep two processes busy: torchrun, spawned ranks, sweep
    workers) run alone: they hold an exclusive lock, every other test a shared one, so the two
    xdist workers never put three busy processes on two cores. The turnstile lets a waiting
    ``two_cores`` test in before the other worker's next test. The wait is outside the test's
    setup, so ``--durations`` shows what the test costs."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if not run:
        yield
        return
    folder = Path(tempfile.gettempdir()) / f"clpr-tests-{run}"
    folder.mkdir(exist_ok=True)
    alone = item.get_closest_marker("two_cores") is not None
    with _flock(folder / "turnstile.lock", fcntl.LOCK_EX):
        handle = open(folder / "cores.lock", "a+")
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
    try:
        yield
    finally:
        fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
        handle.close()


def _benchmark(shared: Path) -> tuple[Path, Path]:
    """(root, prepared) of the tiny benchmark in ``shared``, generated and prepared by the first
    process that asks (the others wait for it). Tests only read it; one that alters it works on
    a copy."""
    from clpr.data.prepare import write_prepared
    from clpr.datasets.synth import prepare_synth
    from clpr.synth.generate import generate

    root, prepared = shared / "bench" / "synth-tiny", shared / "prep" / "synth-tiny-prepared"
    with _flock(shared / "bench.lock", fcntl.LOCK_EX):
        if not (root / "benchmark.json").is_file():
            generate(root, "tiny", seed=0, workers=2, force=True, progress=False)
        if not (prepared / "prepared.json").is_file():
            write_prepared(prepared, "synth", lambda _: prepare_synth(root))
    return root, prepared


@pytest.fixture(scope="session")
def tiny_root(tmp_path_factory) -> Path:
    return _benchmark(_shared_dir(tmp_path_factory))[0]


@pytest.fixture(scope="session")
def tiny_prepared(tmp_path_factory) -> Path:
    return _benchmark(_shared_dir(tmp_path_factory))[1]


def random_cloud(rng: np.random.Generator, n: int = pnv.NUM_POINTS) -> np.ndarray:
    return rng.uniform(-1, 1, size=(n, 3))


def write_run(
    root: Path,
    env: str,
    run: str,
    positions,
    folder="pointcloud_20m",
    csv="pointcloud_locations_20m.csv",
    seed: int = 0,
    t0: int = 1_000_000,
) -> list[int]:
    """A PointNetVLAD run with hand-placed positions (northing, easting); returns timestamps."""
    rng = np.random.default_rng(seed)
    (root / env / run / folder).mkdir(parents=True, exist_ok=True)
    stamps = [t0 + 1_000_000 * i for i in range(len(positions))]
    for t in stamps:
        pnv.write_cloud(root / env / run / folder / f"{t}.bin", random_cloud(rng))
    pnv.write_locations(root / env / run / csv, np.array(stamps), np.asarray(positions, float))
    return stamps


# The cheapest training that still exercises every part of a continual step. Voxels of 0.03 on
# the [-1, 1] clouds halve a tiny MinkLoc3D run (22 s -> 11 s on one AVX2 core).
TINY_ARGS = ["optim.epochs=1", "batch.initial=8", "memory.pairs=8", "eval.batch=64",
             "backbone.params.voxel_size=0.03"]  # fmt: skip


def tiny_config(*overrides: str, protocol: str = TINY_2STEP):
    """``TINY_ARGS + overrides`` for ``protocol``, recorded in the config as ``clpr train
    --protocol`` records it (so that in-process and command-line runs can share a step 1)."""
    from clpr.config import load_config

    return load_config(None, [f"protocol={protocol}", *TINY_ARGS, *overrides])


def _shared_run(shared: Path, *overrides: str, protocol: str = TINY_2STEP) -> Path:
    """A finished run with ``TINY_ARGS + overrides`` in ``shared``, trained by the first process
    that asks for it (the others wait for it and read it)."""
    import hashlib
    import json
    import shutil

    from clpr.engine.train import run_protocol
    from clpr.protocol import load_protocol

    prepared = _benchmark(shared)[1]
    folder = shared / "runs"
    folder.mkdir(exist_ok=True)
    key = hashlib.sha1(json.dumps([protocol, *overrides]).encode()).hexdigest()[:12]
    run, done = folder / key, folder / f"{key}.done"
    with _flock(folder / f"{key}.lock", fcntl.LOCK_EX):
        if not done.is_file():
            if run.exists():  # a worker stopped mid-way
                shutil.rmtree(run)
            cfg = tiny_config(*overrides, protocol=protocol)
            run_protocol(cfg, load_protocol(protocol), prepared, run, progress=False)
            done.write_text(json.dumps(overrides))
    return run


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory):
    """``trained_run(*overrides, protocol=TINY_2STEP) -> folder``: a finished run with
    ``TINY_ARGS + overrides``, trained once per session and shared by every test (and xdist
    worker) that asks for the same one. Tests only read it: pass it as ``initial_from``, load
    it, evaluate it; a test that changes a run copies it first."""
    shared = _shared_dir(tmp_path_factory)

    def get(*overrides: str, protocol: str = TINY_2STEP) -> Path:
        return _shared_run(shared, *overrides, protocol=protocol)

    return get


# The runs several test files share, trained before the tests start, split between the xdist
# workers (each trains every n-th), so that no worker waits idle for another's run and no test's
# time includes them (tests/test_methods.py, test_resume.py, test_distributed.py, test_curve.py).
# An entry is the overrides, or a function of ``get`` (a run that starts from another's step 1).
WARM_RUNS = [
    ("method.name=finetune",),
    ("method.name=kdf",),
    ("method.name=ccl",),
    ("optim.initial_epochs=2", "batch.expansion_threshold=0.9", "method.name=kdf"),
    lambda get: get(
        "optim.initial_epochs=1",
        "optim.epochs=2",
        "method.name=ccl",
        f"initial_from={get('method.name=ccl')}",
    ),
    ("method.name=kdf", "optim.epochs=2", "optim.milestones=[1]"),
]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtestloop(session):
    users = sum("trained_run" in getattr(i, "fixturenames", ()) for i in session.items)
    if session.config.option.collectonly or users < 10:  # a few tests: train what they ask
        yield
        return
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    index = int(worker[2:]) if worker[2:].isdigit() else 0
    shared = _shared_dir(session.config._tmp_path_factory)
    patch = pytest.MonkeyPatch()  # the tests' view of free memory (see _fixed_free_memory)
    patch.setattr("clpr.engine.footprint.available_bytes", lambda device: TEST_FREE_BYTES)
    try:

        def get(*overrides):
            return _shared_run(shared, *overrides)

        for k, entry in enumerate(WARM_RUNS):
            if k % count == index:
                entry(get) if callable(entry) else get(*entry)
    finally:
        patch.undo()
    yield


def tiny_checkpoint(**fields):
    """A ``Checkpoint`` with small plain values (for tests of the files, not of training)."""
    from clpr.run import Checkpoint

    base = dict(
        next_step=0, epoch=0, backbone={"name": "minkloc3d", "params": {}},
        place_kind="triplet", model={"w": torch.ones(2)}, method={}, memory={"pairs": []},
        rng={}, recall=[[float("nan")]], recall_at_1pct=[[float("nan")]], global_epoch=0,
    )  # fmt: skip
    return Checkpoint(**{**base, **fields})


def cli_refused(monkeypatch, capsys, argv) -> str:
    """``clpr ARGV`` refused: exit status 2 and one ``error: …`` line on stderr (returned)."""
    from clpr.cli import main

    monkeypatch.setattr("sys.argv", ["clpr", *map(str, argv)])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    return err
