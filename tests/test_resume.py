"""Resume after SIGKILL: a run killed at several points and continued with `clpr train --resume`
ends with the same recall matrix as an uninterrupted run (bit-identical on CPU, one thread)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import TINY_2STEP

from clpr.engine import checkpoint as ckpt
from clpr.errors import ClprError

ARGS = [
    "--protocol",
    TINY_2STEP,
    "optim.epochs=2",
    "batch.initial=8",
    "memory.pairs=8",
    "eval.batch=64",
]
ENV = {**os.environ, "OMP_NUM_THREADS": "2", "MKL_NUM_THREADS": "2"}  # fixed: exact results


def _cmd(prepared, out, method, *extra):
    return [
        sys.executable,
        "-m",
        "clpr.cli",
        "train",
        *ARGS,
        f"method.name={method}",
        "--prepared",
        str(prepared),
        "--out",
        str(out),
        *extra,
    ]


def _matrix(run):
    rows = json.loads((run / "recall_matrix.json").read_text())["recall_at_1"]
    return np.array([[np.nan if v is None else v for v in r] for r in rows])


def _rows(run):
    path = run / "scalars.csv"
    return len(path.read_text().splitlines()) - 1 if path.is_file() else 0


@pytest.fixture(scope="module")
def references(tiny_prepared, tmp_path_factory):
    base = tmp_path_factory.mktemp("reference")
    out = {}
    for method in ("kdf", "ccl"):
        subprocess.run(
            _cmd(tiny_prepared, base / method, method), check=True, env=ENV, capture_output=True
        )
        out[method] = _matrix(base / method)
    return out


@pytest.mark.parametrize(
    "method, kill_when",
    [
        ("kdf", "rows>=1"),  # during step 1, after its first epoch's checkpoint
        ("kdf", "step_1"),  # between steps: step 1 recorded
        ("ccl", "rows>=3"),  # during step 2 (momentum encoder, bank, projector state)
    ],
)
def test_killed_run_resumes_to_the_same_matrix(
    method, kill_when, references, tiny_prepared, tmp_path
):
    run = tmp_path / "run"
    proc = subprocess.Popen(
        _cmd(tiny_prepared, run, method),
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def reached():
        if kill_when == "step_1":
            return (run / "checkpoints" / "step_1.pt").is_file()
        return _rows(run) >= int(kill_when.split(">=")[1])

    deadline = time.time() + 300
    while not reached() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (run / "checkpoints" / "step_2.pt").exists()
    # What a kill in the middle of a checkpoint write leaves: the previous last.pt, and a partial
    # temporary file beside it, which must be ignored.
    (run / "checkpoints" / ".last.pt.k1ll3d.tmp").write_bytes(b"half a checkpoint")
    result = subprocess.run(
        [sys.executable, "-m", "clpr.cli", "train", "--resume", str(run)],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    np.testing.assert_array_equal(_matrix(run), references[method])
    epochs = [line.split(",")[:2] for line in (run / "scalars.csv").read_text().splitlines()[1:]]
    assert epochs == [["1", "1"], ["1", "2"], ["2", "1"], ["2", "2"]]  # no epoch twice
    assert not ckpt.last_path(run).exists()  # finished: nothing left to resume


def test_a_corrupted_or_truncated_checkpoint_is_refused(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    ckpt.save_last(tmp_path, {"next_step": 1, "epoch": 0})
    assert ckpt.load_last(tmp_path)["next_step"] == 1
    path = ckpt.last_path(tmp_path)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ClprError, match="last.pt: checksum mismatch"):
        ckpt.load_last(tmp_path)
    path.write_bytes(b"garbage")
    with pytest.raises(ClprError, match="last.pt: not a clpr checkpoint"):
        ckpt.load_last(tmp_path)


def test_a_nan_loss_stops_the_step_naming_it_and_keeps_the_last_good_checkpoint(
    tiny_prepared, tmp_path, monkeypatch
):
    import torch

    from clpr.config import load_config
    from clpr.engine.train import run_protocol
    from clpr.methods.kdf import KDF
    from clpr.protocol import load_protocol

    def poisoned(self, batch, out, ctx):
        if ctx.teacher is None:
            return {}
        return {"rkd": out.embedding.sum() * torch.tensor(float("nan"))}

    monkeypatch.setattr(KDF, "loss_terms", poisoned)
    cfg = load_config(None, ARGS[2:] + ["method.name=kdf"])
    run = tmp_path / "run"
    with pytest.raises(ClprError, match="step 2, epoch 1: loss term 'rkd' is nan"):
        run_protocol(cfg, load_protocol(TINY_2STEP), tiny_prepared, run, progress=False)
    state = ckpt.load_last(run)
    assert state["next_step"] == 1 and state["epoch"] == 0  # the start of step 2, intact
    assert (run / "checkpoints" / "step_1.pt").is_file()
    assert not (run / "checkpoints" / "step_2.pt").exists()


def test_resume_refuses_a_finished_run_and_a_checkpoint_of_another_backbone(
    tiny_prepared, tmp_path
):
    import yaml

    from clpr.config import load_config
    from clpr.engine.train import ContinualRun, resume_protocol, run_protocol
    from clpr.protocol import load_protocol

    cfg = load_config(None, ARGS[2:] + ["optim.epochs=1"])
    run = tmp_path / "run"
    run_protocol(cfg, load_protocol(TINY_2STEP), tiny_prepared, run, progress=False)
    with pytest.raises(ClprError, match="nothing to resume"):
        resume_protocol(run)
    state = ContinualRun(cfg, load_protocol(TINY_2STEP), tiny_prepared, run)._state(
        1, 0, None, None, None
    )
    ckpt.save_last(run, {**state, "backbone_name": "pointnetvlad"})
    with pytest.raises(ClprError, match="checkpoint of backbone 'pointnetvlad'"):
        resume_protocol(run)
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["prepared"] == str(tiny_prepared)  # recorded, so resume finds the data
