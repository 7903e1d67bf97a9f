"""The examples run: a new method in one file trains a protocol, and a finished run localises
scans in a few lines of Python (examples/, linked from docs/extending.md and
docs/place-recognition.md)."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import TINY_2STEP

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TINY = ["optim.epochs=1", "optim.initial_epochs=1", "batch.initial=4", "memory.pairs=4",
        "eval.batch=8"]  # fmt: skip


def _python(*args, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip


@pytest.fixture(scope="module")
def my_l2_run(tiny_prepared, tmp_path_factory):
    run = tmp_path_factory.mktemp("examples") / "my-l2"
    res = _python(EXAMPLES / "my_l2.py", "--prepared", tiny_prepared, "--out", run, "--protocol",
                  TINY_2STEP, *TINY, cwd=run.parent)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    return run, res.stdout


def test_the_one_file_method_trains_and_its_term_is_not_zero(my_l2_run):
    run, out = my_l2_run
    assert "Recall@1 after each step" in out
    with (run / "scalars.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    terms = {r["step"]: json.loads(r["terms"]) for r in rows}  # the last epoch's, per step
    assert "l2" not in terms["1"] and terms["2"]["l2"] > 0  # its own term, from step 2 on


def test_the_place_recognizer_example_localises_scans(tiny_prepared, tmp_path):
    run = tmp_path / "kdf"
    res = _python("-m", "clpr.cli", "train", "--protocol", TINY_2STEP, "--prepared", tiny_prepared,
                  "--out", run, "method.name=kdf", *TINY, cwd=tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    res = _python(EXAMPLES / "recognize.py", run, "--prepared", tiny_prepared, "--env", "urban",
                  "--queries", "5", cwd=run.parent)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    found = res.stdout.strip().splitlines()[-1]
    assert found.endswith("m of their true position") and found.split()[2] == "5"
