"""Resume after SIGKILL: a run killed at several points and continued with `clpr train --resume`
ends with the same recall matrix as an uninterrupted run (bit-identical on CPU, one thread)."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from conftest import TINY_2STEP, TINY_ARGS, tiny_checkpoint, tiny_config

from clpr.engine.state import logged_rows
from clpr.errors import ClprError
from clpr.run import RunFolder

# Two epochs in step 1 (a kill inside it), the batch grown after its first epoch (the size is
# restored mid-step). The same config as tests/test_distributed.py's KDF runs.
KDF = ("optim.initial_epochs=2", "batch.expansion_threshold=0.9", "method.name=kdf")
# CCL from the session's contrastive step 1 (initial_from), two epochs in step 2
CCL = ("optim.initial_epochs=1", "optim.epochs=2", "method.name=ccl")
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}  # fixed: exact results


def _cmd(prepared, out, *overrides):
    return [
        sys.executable,
        "-m",
        "clpr.cli",
        "train",
        "--protocol",
        TINY_2STEP,
        *TINY_ARGS,
        *overrides,
        "--prepared",
        str(prepared),
        "--out",
        str(out),
    ]


def _matrix(run):
    rows = json.loads((run / "recall_matrix.json").read_text())["recall_at_1"]
    return np.array([[np.nan if v is None else v for v in r] for r in rows])


def _rows(run):
    path = run / "scalars.csv"
    return len(path.read_text().splitlines()) - 1 if path.is_file() else 0


# What the killed runs are compared with: the session's uninterrupted runs of the same config
# (trained in-process: the same code and thread count give the same bits).
@pytest.mark.parametrize(
    "method, kill_when",
    [
        ("kdf", "rows>=1"),  # during step 1, after its first epoch's checkpoint
        ("kdf", "step_1"),  # between steps: step 1 recorded
        # a run started from another run's step 1, killed at its step boundary (the projector
        # it restored is not built yet) and inside step 2 (momentum encoder, bank, projector)
        ("ccl", "step_1"),
        ("ccl", "mid-step 2"),
    ],
)
def test_killed_run_resumes_to_the_same_matrix(
    method, kill_when, trained_run, tiny_prepared, tmp_path
):
    overrides = list(KDF)
    if method == "ccl":
        overrides = [*CCL, f"initial_from={trained_run('method.name=ccl')}"]
    reference = trained_run(*overrides)
    run = tmp_path / "run"
    proc = subprocess.Popen(
        _cmd(tiny_prepared, run, *overrides),
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def reached():
        if kill_when == "step_1":
            return (run / "checkpoints" / "step_1.pt").is_file()
        if kill_when == "mid-step 2":
            state = RunFolder(run).load_last()
            return state is not None and (state.next_step, state.epoch) == (1, 1)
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
    np.testing.assert_array_equal(_matrix(run), _matrix(reference))
    epochs = [line.split(",")[:2] for line in (run / "scalars.csv").read_text().splitlines()[1:]]
    schedule = {"kdf": ["11", "12", "21"], "ccl": ["21", "22"]}[method]  # ccl: step 2 only
    assert ["".join(e) for e in epochs] == schedule  # no epoch twice
    boards = [0, 1, 2] if method == "kdf" else [1, 2]  # global epochs count step 1's
    assert _board_steps(run / "tensorboard" / "train", "lr") == boards  # nor in TensorBoard
    assert not RunFolder(run).last_path.exists()  # finished: nothing left to resume


def _board_steps(folder, suffix):
    """The steps TensorBoard shows for the tags ending in ``suffix`` (events it purged left out)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    board = EventAccumulator(str(folder))
    board.Reload()
    tags = [t for t in board.Tags()["scalars"] if t.endswith(suffix)]
    return sorted(e.step for t in tags for e in board.Scalars(t))


def _session_starts(folder):
    """The purge steps that the event files of ``folder`` announce (SessionLog START events)."""
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
    from tensorboard.compat.proto.event_pb2 import SessionLog

    return [
        event.step
        for path in sorted(folder.iterdir())
        for event in EventFileLoader(str(path)).Load()
        if event.HasField("session_log") and event.session_log.status == SessionLog.START
    ]


def test_a_resumed_scalar_log_replaces_the_events_written_after_its_checkpoint(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    def epoch_row(step, epoch):
        return {"step": step, "epoch": epoch, "batch_size": 8, "lr": 1e-3, "non_zero_share": 0.5}

    folder = RunFolder(tmp_path)
    log = folder.scalar_log()
    for g, (step, epoch) in enumerate([(1, 1), (1, 2), (2, 1), (2, 2)]):
        log.write(epoch_row(step, epoch), {"place": 10.0 + g}, g)
    log.recall(1, {"a": 50.0})
    log.recall(2, {"a": 40.0})  # written, but the run is killed before step 2's checkpoint
    log.close()
    # resumed from the checkpoint after step 1, epoch 2 (global epoch 2, one step recorded)
    at_step_2 = SimpleNamespace(next_step=1, epoch=0)
    log = folder.scalar_log(keep=logged_rows(at_step_2), resumed_at=(2, 1))
    for g, (step, epoch) in [(2, (2, 1)), (3, (2, 2))]:
        log.write(epoch_row(step, epoch), {"place": 20.0 + g}, g)
    log.recall(2, {"a": 45.0})
    log.close()

    # the resumed session tells TensorBoard where it continues (its purge step) ...
    assert _session_starts(tmp_path / "tensorboard" / "train") == [2]
    assert _session_starts(tmp_path / "tensorboard" / "recall") == [2]
    # ... and what TensorBoard shows is each epoch once, the retrained values
    train = EventAccumulator(str(tmp_path / "tensorboard" / "train"))
    train.Reload()
    losses = {
        e.step: e.value
        for t in ("step_1/loss_place", "step_2/loss_place")
        for e in train.Scalars(t)
    }
    assert _board_steps(tmp_path / "tensorboard" / "train", "loss_place") == [0, 1, 2, 3]
    assert losses == {0: 10.0, 1: 11.0, 2: 22.0, 3: 23.0}
    recall = EventAccumulator(str(tmp_path / "tensorboard" / "recall"))
    recall.Reload()
    assert [(e.step, e.value) for e in recall.Scalars("recall_at_1/a")] == [(1, 50.0), (2, 45.0)]
    assert [r.split(",")[:2] for r in (tmp_path / "scalars.csv").read_text().splitlines()[1:]] == [
        ["1", "1"],
        ["1", "2"],
        ["2", "1"],
        ["2", "2"],
    ]


def test_a_corrupted_or_truncated_checkpoint_is_refused(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    folder = RunFolder(tmp_path)
    folder.save_last(tiny_checkpoint(next_step=1))
    assert folder.load_last().next_step == 1
    path = folder.last_path
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ClprError, match="last.pt: checksum mismatch"):
        folder.load_last()
    path.write_bytes(b"garbage")
    with pytest.raises(ClprError, match="last.pt: not a clpr checkpoint"):
        folder.load_last()


def test_a_nan_loss_stops_the_step_naming_it_and_keeps_the_last_good_checkpoint(
    tiny_prepared, tmp_path, monkeypatch
):
    import torch

    from clpr.engine.train import run_protocol
    from clpr.methods.kdf import KDF
    from clpr.protocol import load_protocol

    def poisoned(self, batch, out, ctx):
        if ctx.teacher is None:
            return {}
        return {"rkd": out.embedding.sum() * torch.tensor(float("nan"))}

    monkeypatch.setattr(KDF, "loss_terms", poisoned)
    cfg = tiny_config("method.name=kdf")
    run = tmp_path / "run"
    with pytest.raises(ClprError, match="step 2, epoch 1: loss term 'rkd' is nan"):
        run_protocol(cfg, load_protocol(TINY_2STEP), tiny_prepared, run, progress=False)
    state = RunFolder(run).load_last()
    assert state.next_step == 1 and state.epoch == 0  # the start of step 2, intact
    assert (run / "checkpoints" / "step_1.pt").is_file()
    assert not (run / "checkpoints" / "step_2.pt").exists()


def test_resume_refuses_a_finished_run_and_a_checkpoint_of_another_backbone(
    trained_run, tiny_prepared, tmp_path
):
    import shutil

    import yaml

    from clpr.engine import run_state
    from clpr.engine.loop import ContinualRun
    from clpr.engine.train import resume_protocol
    from clpr.protocol import load_protocol

    cfg = tiny_config("method.name=finetune")
    run = tmp_path / "run"
    shutil.copytree(trained_run("method.name=finetune"), run)  # a finished run, changed below
    with pytest.raises(ClprError, match="nothing to resume"):
        resume_protocol(run)
    folder = RunFolder(run)
    loop = ContinualRun(cfg, load_protocol(TINY_2STEP), tiny_prepared, folder)
    state = run_state.checkpoint_of(loop, 1)
    folder.save_last(dataclasses.replace(state, backbone={"name": "pointnetvlad"}))
    with pytest.raises(ClprError, match="checkpoint of backbone 'pointnetvlad'"):
        resume_protocol(run)
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["prepared"] == str(tiny_prepared)  # recorded, so resume finds the data


def test_a_run_resumed_with_a_lowered_batch_cap_never_exceeds_it(
    tiny_prepared, tmp_path, monkeypatch
):
    """A run whose batch outgrew the memory is resumed with a smaller ``batch.max``."""
    import yaml

    from clpr.engine.train import resume_protocol, run_protocol
    from clpr.methods.finetune import FineTune
    from clpr.protocol import load_protocol

    class OutOfMemory(Exception):
        pass

    def killed_in_step_2_epoch_2(self, batch, out, ctx):
        if (ctx.step, ctx.epoch) == (1, 1):
            raise OutOfMemory
        return {}

    overrides = ["batch.initial=8", "batch.expansion_threshold=1.0"]  # grows after every epoch
    cfg = tiny_config("optim.epochs=2", *overrides, "method.name=finetune")
    run = tmp_path / "run"
    with monkeypatch.context() as patch:
        patch.setattr(FineTune, "loss_terms", killed_in_step_2_epoch_2)
        with pytest.raises(OutOfMemory):
            run_protocol(cfg, load_protocol(TINY_2STEP), tiny_prepared, run, progress=False)
    assert RunFolder(run).load_last().batch_size == 11  # 8 x 1.4 after step 2's first epoch
    config = yaml.safe_load((run / "config.yaml").read_text())
    config["batch"]["max"] = 9
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    resume_protocol(run, progress=False)
    sizes = [r.split(",")[2] for r in (run / "scalars.csv").read_text().splitlines()[1:]]
    assert sizes == ["8", "11", "8", "9"]  # step 2, epoch 2 at the new cap


def test_a_full_disk_stops_in_one_line_keeps_the_last_checkpoint_and_resumes_identically(
    trained_run, tiny_prepared, tmp_path, monkeypatch
):
    import errno

    from clpr.engine.train import resume_protocol, run_protocol
    from clpr.io import atomic
    from clpr.protocol import load_protocol

    cfg = tiny_config(*KDF)
    protocol = load_protocol(TINY_2STEP)
    final = torch.load(trained_run(*KDF) / "checkpoints" / "step_2.pt")
    reference = np.array(final["recall"], dtype=float)  # unrounded, as run_protocol returns it
    real_replace, calls = os.replace, []

    def full_disk(src, dst):
        if str(dst).endswith("last.pt"):
            calls.append(dst)
            if len(calls) == 3:  # the step-boundary checkpoint finds the disk full
                raise OSError(errno.ENOSPC, "No space left on device")
        return real_replace(src, dst)

    run = tmp_path / "run"
    with monkeypatch.context() as patch:
        patch.setattr(atomic.os, "replace", full_disk)
        with pytest.raises(ClprError) as exc:
            run_protocol(cfg, protocol, tiny_prepared, run, progress=False)
    message = str(exc.value)
    assert "last.pt: cannot write (No space left on device)" in message and "\n" not in message
    assert f"clpr train --resume {run}" in message
    assert not list(run.rglob("*.tmp")) and not list(run.rglob(".*.tmp"))  # no temp files
    assert RunFolder(run).load_last().epoch >= 1  # the last good checkpoint survived
    np.testing.assert_array_equal(resume_protocol(run, progress=False), reference)


def test_every_write_helper_turns_os_errors_into_one_line(tmp_path, monkeypatch):
    import errno

    from clpr.io import atomic

    target = tmp_path / "out" / "results.json"
    atomic.write_json(target, {"a": 1})

    def denied(*_args, **_kwargs):
        raise OSError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(atomic.os, "fsync", denied)
    with pytest.raises(ClprError, match=r"results.json: cannot write \(Permission denied\); "
                       "the previous file is kept"):  # fmt: skip
        atomic.write_json(target, {"a": 2})
    assert json.loads(target.read_text()) == {"a": 1}
    assert sorted(p.name for p in target.parent.iterdir()) == ["results.json"]
    with pytest.raises(ClprError, match=r"folder: cannot write \(Permission denied\); nothing"):
        with atomic.staging_dir(tmp_path / "folder") as tmp:
            (tmp / "x").write_text("partial")
            raise OSError(errno.EROFS, "Permission denied")
    assert not (tmp_path / "folder").exists()
    assert [p for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_run_stopped_after_step_1_resumes_to_the_full_runs_matrix(
    trained_run, tiny_prepared, tmp_path
):
    from typer.testing import CliRunner

    from clpr.cli import app

    run = tmp_path / "run"
    args = ["train", "--protocol", TINY_2STEP, "--prepared", str(tiny_prepared), "--out",
            str(run), "--until-step", "1", *TINY_ARGS, "method.name=finetune"]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "stopped after step 1 of 2" in result.output
    folder = RunFolder(run)
    assert folder.has_step(1) and not folder.has_step(2) and folder.last_path.is_file()
    result = CliRunner().invoke(app, ["train", "--resume", str(run)])
    assert result.exit_code == 0, result.output
    full = RunFolder(trained_run("method.name=finetune"))
    np.testing.assert_array_equal(
        np.array(folder.recall()["recall_at_1"], dtype=float),
        np.array(full.recall()["recall_at_1"], dtype=float),
    )
    assert not folder.last_path.is_file()  # finished
