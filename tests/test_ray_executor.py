"""``clpr sweep --executor ray`` against a real one-node Ray cluster (``ray start --head`` here):
the local pool's table, a follower that waits for its leader's step 1, a stopped cell that
continues. Skipped where the cluster extra is not installed."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import TINY_2STEP

from clpr.engine import loop
from clpr.errors import ClprError
from clpr.results.spec import load_sweep
from clpr.run import RunFolder
from clpr.sweep.cells import build_cells, run_cell, state
from clpr.sweep.ray_executor import log_path
from clpr.sweep.runner import run_sweep

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'clpr[cluster]')")

SPEC = {
    "name": "r",
    "protocol": TINY_2STEP,
    "overrides": [
        "optim.epochs=1",
        "optim.initial_epochs=2",
        "batch.initial=8",
        "memory.pairs=8",
        "eval.batch=64",
        "backbone.params.voxel_size=0.03",
    ],
    "methods": [{"name": "finetune"}, {"name": "kdf", "label": "KDF"}],
    "backbones": [{"name": "minkloc3d"}],
    "seeds": [0],
    "resources": {"cpus": 1},
}


@pytest.fixture(scope="module")
def ray_cluster():
    """A one-node cluster started as a user would, and stopped after the module. Recent Ray
    clusters take a token (``ray get-auth-token --generate``); the test's own one goes to the
    cluster and to this process (the driver) through ``RAY_AUTH_TOKEN``."""
    import secrets

    binary = str(Path(sys.executable).parent / "ray")
    kept = {k: os.environ.get(k) for k in ("RAY_AUTH_TOKEN", "RAY_USAGE_STATS_ENABLED")}
    os.environ.update(RAY_AUTH_TOKEN=secrets.token_hex(32), RAY_USAGE_STATS_ENABLED="0")
    env = dict(os.environ)
    start = subprocess.run(
        [binary, "start", "--head", "--num-cpus", "2", "--object-store-memory", str(80 * 2**20),
         "--include-dashboard=false", "--disable-usage-stats"],
        capture_output=True, text=True, env=env, timeout=180,
    )  # fmt: skip
    if start.returncode != 0:
        last = (start.stderr.strip() or start.stdout.strip() or "?").splitlines()[-1]
        os.environ.update({k: v for k, v in kept.items() if v is not None})
        pytest.skip(f"ray start --head failed on this machine: {last}")
    try:
        yield "auto"
    finally:
        subprocess.run([binary, "stop", "--force"], capture_output=True, env=env, timeout=120)
        for key, value in kept.items():
            os.environ.pop(key, None) if value is None else os.environ.__setitem__(key, value)


def _spec(tmp_path, prepared):
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({**SPEC, "prepared": str(prepared)}))
    return load_sweep(path)


def _stopped_in_step_1(cell, spec, prepared, monkeypatch):
    """The leader's cell stopped after its first epoch (a scheduler's time limit, say)."""

    class Stopped(Exception):
        pass

    original = loop.ContinualRun._epoch

    def stop_after_one(self, step, epoch):
        if epoch == 1:
            raise Stopped
        original(self, step, epoch)

    with monkeypatch.context() as patch:
        patch.setattr(loop.ContinualRun, "_epoch", stop_after_one)
        with pytest.raises(Stopped):
            run_cell(cell.config.model_dump(), spec.protocol, str(prepared), str(cell.folder), 1,
                     False)  # fmt: skip
    state = RunFolder(cell.folder).load_last()
    assert (state.next_step, state.epoch) == (0, 1)  # inside step 1


@pytest.mark.two_cores
def test_a_sweep_through_ray_gives_the_local_pools_table_and_continues_a_stopped_cell(
    ray_cluster, tmp_path, tiny_prepared, monkeypatch
):
    spec = _spec(tmp_path, tiny_prepared)
    local = run_sweep(spec, tmp_path / "local", jobs=1, echo=lambda m: None, threads=1,
                      report=False)  # fmt: skip
    out = tmp_path / "ray"
    leader, follower = build_cells(spec, out)
    _stopped_in_step_1(leader, spec, tiny_prepared, monkeypatch)
    messages = []
    on_ray = run_sweep(spec, out, echo=messages.append, report=False, executor="ray",
                       ray_address=ray_cluster)  # fmt: skip
    assert on_ray == local  # the same cells, the same table
    assert all(state(c) == "done" for c in (leader, follower))
    assert "[sweep] minkloc3d/kdf/seed0: submitted to Ray (after minkloc3d/finetune/seed0's " \
        "step 1)" in messages  # fmt: skip
    # the follower started only once its leader's step 1 was on disk
    step_one = RunFolder(leader.folder).step_path(1).stat().st_mtime
    assert (follower.folder / RunFolder.CONFIG).stat().st_mtime >= step_one
    assert log_path(out, leader).is_file() and log_path(out, follower).is_file()
    rows = RunFolder(leader.folder).recall()["recall_at_1"]
    assert rows == RunFolder(tmp_path / "local" / leader.folder.relative_to(out)).recall()[
        "recall_at_1"]  # fmt: skip


def test_a_cell_that_fails_on_ray_is_named_with_its_log(ray_cluster, tmp_path, tiny_prepared):
    spec = _spec(tmp_path, tiny_prepared)
    spec.methods = spec.methods[:1]
    spec.overrides = [*spec.overrides, "memory.policy=no-such-policy"]
    with pytest.raises(ClprError, match=r"finetune/seed0: .*no-such-policy.*\(log: .*\.log\)"):
        run_sweep(spec, tmp_path / "out", echo=lambda m: None, report=False, executor="ray",
                  ray_address=ray_cluster)  # fmt: skip


def test_ray_refuses_a_step_1_trained_again_to_other_weights_than_its_records(
    ray_cluster, tmp_path, tiny_prepared
):
    """The local pool's step-1 guard on Ray: the follower is never submitted."""
    import dataclasses

    from clpr.results.ledger import Ledger

    spec = _spec(tmp_path, tiny_prepared)
    ledger = Ledger(tmp_path / "results")
    run_sweep(spec, tmp_path / "first", echo=lambda m: None, ledger=ledger.root, threads=1,
              report=False)  # fmt: skip
    leader = ledger.get("r", "minkloc3d", "finetune", 0)
    ledger.put(dataclasses.replace(leader, step_one={**leader.step_one, "sha256": "other"}))
    ledger.path("r", "minkloc3d", "KDF", 0).unlink()  # another machine: the follower to run
    out = tmp_path / "second"
    messages = []
    with pytest.raises(ClprError, match=r"minkloc3d/finetune/seed0: its step 1 trained here "
                       r"\(\w{12}\) is not the one 1 recorded cells continued from \(other"):
        run_sweep(spec, out, echo=messages.append, ledger=ledger.root, report=False,
                  executor="ray", ray_address=ray_cluster)  # fmt: skip
    leader_cell, follower = build_cells(spec, out)
    assert RunFolder(leader_cell.folder).has_step(1)  # its step 1 trained again here
    assert not follower.folder.exists()  # never submitted
    assert not any(m.startswith("[sweep] minkloc3d/kdf/seed0: submitted") for m in messages)


def test_a_row_that_takes_its_twins_steps_is_submitted_once_the_twin_has_finished(
    ray_cluster, tmp_path, tiny_prepared
):
    spec = _spec(tmp_path, tiny_prepared)
    spec.methods = spec.methods[:1] + [
        type(spec.methods[1])(name="kdf", params={"fusion": False}, label="RKD + DKD"),
        spec.methods[1],  # KDF: RKD + DKD's steps, evaluated with fusion
    ]
    out = tmp_path / "ray"
    messages = []
    run_sweep(spec, out, echo=messages.append, report=False, executor="ray",
              ray_address=ray_cluster)  # fmt: skip
    _, trained, fused = build_cells(spec, out)
    assert fused.source is trained and fused.takes_every_step
    assert f"[sweep] {fused.name}: submitted to Ray (after {trained.name} finished)" in messages
    assert state(fused) == "done"
    last = RunFolder(trained.folder).step_path(2).stat().st_mtime
    assert (fused.folder / RunFolder.CONFIG).stat().st_mtime >= last
