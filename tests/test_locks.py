"""One writer per run folder and per sweep folder, tested with real second processes."""

import os
import signal
import subprocess
import sys

import pytest
import yaml
from conftest import TINY_2STEP

from clpr.config import load_config
from clpr.protocol import load_protocol
from clpr.run import RunFolder

ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
HOLD = (
    "import sys, time; from clpr.io.lock import FolderLock; "
    "lock = FolderLock(sys.argv[1]); lock.acquire(); print('locked', flush=True); time.sleep(120)"
)


def _holder(folder):
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE, text=True, env=ENV
    )
    assert proc.stdout.readline().strip() == "locked"
    return proc


def _clpr(*args):
    return subprocess.run(
        [sys.executable, "-m", "clpr.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV,
    )


def _interrupted_run(tiny_prepared, run, monkeypatch):
    from clpr.engine.train import run_protocol
    from clpr.methods.finetune import FineTune

    class Stop(Exception):
        pass

    def stop_in_step_2(self, batch, out, ctx):
        if ctx.step == 1:
            raise Stop
        return {}

    cfg = load_config(None, ["optim.epochs=1", "batch.initial=8", "memory.pairs=8"])
    with monkeypatch.context() as patch:
        patch.setattr(FineTune, "loss_terms", stop_in_step_2)
        with pytest.raises(Stop):
            run_protocol(cfg, load_protocol(TINY_2STEP), tiny_prepared, run, progress=False)
    assert RunFolder(run).load_last() is not None


def test_a_second_writer_is_refused_with_the_holders_pid_and_a_dead_holders_lock_is_taken(
    tiny_prepared, tmp_path, monkeypatch
):
    run = tmp_path / "run"
    _interrupted_run(tiny_prepared, run, monkeypatch)
    holder = _holder(run)
    try:
        res = _clpr("train", "--resume", run)
        assert res.returncode == 2
        err = res.stderr.strip()
        assert (
            len(err.splitlines()) == 1
            and f"in use by another clpr process (pid {holder.pid})" in err
        )
        res = _clpr("train", "--protocol", TINY_2STEP, "--prepared", tiny_prepared, "--out", run,
                    "--force", "optim.epochs=1")  # fmt: skip
        assert res.returncode == 2 and f"pid {holder.pid}" in res.stderr  # not replaced
        assert RunFolder(run).load_last() is not None
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    res = _clpr("train", "--resume", run)  # the dead process's lock is taken over
    assert res.returncode == 0, res.stderr
    assert (run / "checkpoints" / "step_2.pt").is_file()


def test_one_sweep_process_per_sweep_folder(tiny_prepared, tmp_path):
    spec = {
        "name": "t",
        "protocol": TINY_2STEP,
        "prepared": str(tiny_prepared),
        "methods": [{"name": "finetune"}],
        "backbones": [{"name": "minkloc3d"}],
        "seeds": [0],
        "ledger": None,
    }
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    out.mkdir()
    holder = _holder(out)
    try:
        res = _clpr("sweep", path, "--out", out, "--render-only")
        assert (
            res.returncode == 2
            and f"sweep folder in use by another clpr process (pid {holder.pid})" in res.stderr
        )
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert _clpr("sweep", path, "--out", out, "--render-only").returncode == 0
