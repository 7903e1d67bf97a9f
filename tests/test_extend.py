"""Extending a finished run with one more environment (``clpr train --extend``): the same as
training the longer protocol in one go, the parent never touched, bad requests refused before
anything is written, and the extended run resumable."""

import hashlib
import json
import shutil

import pytest
import torch
from conftest import TINY_3STEP, cli_refused

from clpr.engine import loop
from clpr.engine.train import extend_protocol, resume_protocol
from clpr.run import RunFolder


def _fingerprint(folder):
    """Every file of a folder with its bytes' hash."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}  # fmt: skip


def _same_training(a, b, step):
    ma, mb = RunFolder(a).recall(), RunFolder(b).recall()
    assert ma == mb
    wa, wb = RunFolder(a).load_step(step).model, RunFolder(b).load_step(step).model
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


@pytest.mark.parametrize("method", ["finetune", "kdf"])
def test_extending_a_finished_run_equals_training_the_longer_protocol_in_one_go(
    method, trained_run, tiny_prepared, tmp_path
):
    parent = trained_run(f"method.name={method}")
    before = _fingerprint(parent)
    extended = tmp_path / "extended"
    extend_protocol(parent, "riverside", extended, tiny_prepared, progress=False)
    in_one_go = trained_run(f"method.name={method}", protocol=TINY_3STEP)
    _same_training(extended, in_one_go, 3)
    matrix = RunFolder(extended).recall()
    assert matrix["environments"] == ["urban", "campus", "unseen", "riverside"]
    assert matrix["steps"] == ["step 1", "step 2", "step 3"]  # a row and a column more
    assert _fingerprint(parent) == before  # the parent is only read
    assert RunFolder(extended).parent()["run"] == str(parent.resolve())
    for step in (1, 2):  # the extended folder tells the whole story
        assert RunFolder(extended).has_step(step)
    assert not RunFolder(extended).last_path.exists()
    from clpr.report.runner import write_report

    write_report([parent, extended], tmp_path / "report")  # shown like any other run
    assert "riverside" in (tmp_path / "report" / "results.md").read_text()


def test_an_extended_run_interrupted_in_its_new_step_resumes_to_the_same_result(
    trained_run, tiny_prepared, tmp_path, monkeypatch
):
    parent = trained_run("method.name=finetune")
    reference = tmp_path / "reference"
    extend_protocol(parent, "riverside", reference, tiny_prepared, progress=False)

    class Killed(Exception):
        pass

    def killed(self, step, epoch):
        raise Killed

    with monkeypatch.context() as patch:
        patch.setattr(loop.ContinualRun, "_epoch", killed)
        with pytest.raises(Killed):
            extend_protocol(parent, "riverside", tmp_path / "run", tiny_prepared, progress=False)
    assert RunFolder(tmp_path / "run").load_last().next_step == 2  # resumable from the start
    resume_protocol(tmp_path / "run", progress=False)
    _same_training(tmp_path / "run", reference, 3)


def test_bad_extensions_are_refused_in_one_line_before_anything_is_written(
    trained_run, tiny_prepared, tmp_path, monkeypatch, capsys
):
    parent = trained_run("method.name=finetune")
    out = tmp_path / "new"
    base = ["train", "--extend", parent, "--out", out, "--prepared", tiny_prepared]
    cases = {
        "campus": "the run trained it already",
        "nowhere": "holds no training tuples and evaluation set of 'nowhere'",
        "unseen": "holds no training tuples and evaluation set of 'unseen'",  # evaluation only
    }
    for env, message in cases.items():
        assert message in cli_refused(monkeypatch, capsys, [*base, "--env", env])
    unfinished = tmp_path / "unfinished"
    shutil.copytree(parent, unfinished)
    RunFolder(unfinished).step_path(2).unlink()
    err = cli_refused(monkeypatch, capsys, ["train", "--extend", unfinished, "--env", "riverside",
                                         "--out", out, "--prepared", tiny_prepared])  # fmt: skip
    assert "not a finished run" in err
    lacking = tmp_path / "lacking"  # a prepared folder without the run's urban
    shutil.copytree(tiny_prepared, lacking)
    index = json.loads((lacking / "prepared.json").read_text())
    del index["environments"]["urban"]
    (lacking / "prepared.json").write_text(json.dumps(index))
    err = cli_refused(monkeypatch, capsys, [*base[:-1], lacking, "--env", "riverside"])
    assert "holds no evaluation set of 'urban', which the run trained" in err
    assert "--env NAME" in cli_refused(monkeypatch, capsys, base)
    assert "give --extend RUN" in cli_refused(monkeypatch, capsys, ["train", "--env", "riverside"])
    assert not out.exists()
    err = cli_refused(monkeypatch, capsys, [*base[:3], "--out", parent, "--env", "riverside"])
    assert "the run being extended" in err
