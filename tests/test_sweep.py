"""clpr sweep end to end on the tiny benchmark: cells, shared step 1, tables, and continuing
after the process was killed."""

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import TINY_2STEP, TINY_JOINT

from clpr.errors import ClprError
from clpr.protocol import load_protocol
from clpr.results.spec import load_sweep
from clpr.run import RunFolder
from clpr.sweep.cells import build_cells, state
from clpr.sweep.runner import commands, run_sweep

SPEC = {
    "name": "t",
    "protocol": TINY_2STEP,
    "overrides": [
        "optim.epochs=1",
        "batch.initial=8",
        "memory.pairs=8",
        "eval.batch=64",
        "backbone.params.voxel_size=0.03",
    ],
    "methods": [{"name": "finetune"}, {"name": "kdf", "label": "KDF"}],
    "backbones": [{"name": "minkloc3d"}],
    "seeds": [0],
    "tables": ["methods", "generalization"],
}


def _file(tmp_path, prepared, **extra):
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({**SPEC, "prepared": str(prepared), **extra}))
    return path


def test_reused_sweeps_are_the_named_folders_beside_this_one_that_exist(tmp_path):
    spec = load_sweep(_file(tmp_path, tmp_path, reuse_sweeps=["a", "missing", "t"]))
    (tmp_path / "a").mkdir()
    (tmp_path / "t").mkdir()  # this sweep's own folder is not a source of reuse
    given = [tmp_path / "elsewhere"]
    assert spec.reused_folders(tmp_path / "t", given) == [str(given[0]), str(tmp_path / "a")]
    assert spec.reused_folders(tmp_path / "t", [tmp_path / "a"]) == [str(tmp_path / "a")]
    with pytest.raises(ClprError, match="'reuse_sweeps': .*'../a' is not a sweep name"):
        load_sweep(_file(tmp_path, tmp_path, reuse_sweeps=["../a"]))


def test_sweep_file_errors_name_the_key(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**SPEC, "tables": ["table9"]}))
    with pytest.raises(ClprError, match="'tables': .*unknown table 'table9'"):
        load_sweep(path)
    path.write_text(yaml.safe_dump({**SPEC, "methodz": []}))
    with pytest.raises(ClprError, match="'methodz': Extra inputs"):
        load_sweep(path)
    with pytest.raises(ClprError, match="sweep file not found"):
        load_sweep(tmp_path / "none.yaml")


def test_a_claim_or_reference_naming_no_row_fails_when_the_file_is_read(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**SPEC, "claims": ["mR@1[KDF] >= mR@1[Fine-tuning]"]}))
    with pytest.raises(ClprError, match=r"claim 'mR@1.*no row 'Fine-tuning'; rows: finetune, KDF"):
        load_sweep(path)
    path.write_text(yaml.safe_dump({**SPEC, "reference": "kdf"}))
    with pytest.raises(ClprError, match=r"^\S+s.yaml: reference: no row 'kdf'"):
        load_sweep(path)
    good = {**SPEC, "reference": "KDF", "claims": ["F[KDF] < F[finetune]"]}
    path.write_text(yaml.safe_dump(good))
    assert load_sweep(path).reference == "KDF"


def test_every_shipped_sweep_file_loads_and_gives_its_cells(tmp_path):
    shipped = sorted((Path(__file__).resolve().parents[1] / "sweeps").glob("*.yaml"))
    assert len(shipped) > 20
    for path in shipped:
        spec = load_sweep(path)
        cells = build_cells(spec, tmp_path / spec.name)
        assert len(cells) == len(spec.methods) * len(spec.seeds) * len(spec.backbones), path


def test_cells_share_step_1_within_a_loss_kind(tmp_path, tiny_prepared):
    spec = load_sweep(_file(tmp_path, tiny_prepared))
    spec.methods.append(spec.methods[0].model_copy(update={"name": "ccl", "group": "contrastive"}))
    cells = build_cells(spec, tmp_path / "out")
    by = {c.method.name: c for c in cells}
    assert by["finetune"].source is None and by["kdf"].source is by["finetune"]
    assert by["ccl"].source is None  # another place-recognition loss: its own step 1
    lines = commands(spec, tmp_path / "out", tmp_path / "sweep.yaml")
    # the file's order: each leader before the cells that share its step 1
    assert len(lines) == 3 and "# after" in lines[1] and "# after" not in lines[2]


def test_row_order_runs_a_rows_seeds_first_and_keeps_each_seeds_step_1(tmp_path, tiny_prepared):
    spec = load_sweep(_file(tmp_path, tiny_prepared, seeds=[0, 1], order="row"))
    cells = build_cells(spec, tmp_path / "out")
    assert [(c.method.name, c.seed) for c in cells] == [
        ("finetune", 0), ("finetune", 1), ("kdf", 0), ("kdf", 1)
    ]  # fmt: skip
    assert [c.source.seed if c.source else None for c in cells] == [None, None, 0, 1]
    by_seed = build_cells(load_sweep(_file(tmp_path, tiny_prepared, seeds=[0, 1])), tmp_path / "o")
    assert [(c.method.name, c.seed) for c in by_seed] == [
        ("finetune", 0), ("kdf", 0), ("finetune", 1), ("kdf", 1)
    ]  # fmt: skip
    with pytest.raises(ClprError, match="'order'"):
        load_sweep(_file(tmp_path, tiny_prepared, order="method"))


def test_a_cell_folder_of_another_config_than_the_edited_sweep_file_is_refused(
    tmp_path, tiny_prepared
):
    """The sweep file edited between sessions (a schedule, say): a cell folder it left would
    continue as the old experiment under the new row; refused before anything runs."""
    from clpr.sweep.cells import refuse_changed_cells

    spec = load_sweep(_file(tmp_path, tiny_prepared))
    cells = build_cells(spec, tmp_path / "out")
    first = cells[0]
    protocol = load_protocol(first.protocol).model_dump()
    RunFolder.create(first.folder, first.config.model_dump(mode="json"), protocol, force=False)
    refuse_changed_cells(spec, cells)  # the same config: it continues
    edited = load_sweep(
        _file(tmp_path, tiny_prepared, overrides=[*SPEC["overrides"], "optim.epochs=3"])
    )
    with pytest.raises(ClprError) as exc:
        refuse_changed_cells(edited, build_cells(edited, tmp_path / "out"))
    message = str(exc.value)
    assert "finetune/seed0: trained with another config than sweep 't'" in message
    assert "(optim.epochs: 1 there, 3 in the sweep file)" in message and "\n" not in message
    # learning curves only observe a run: asking for them (or fewer) later is the same cell
    observed = load_sweep(
        _file(tmp_path, tiny_prepared, overrides=[*SPEC["overrides"], "eval.curve_every=3"])
    )
    refuse_changed_cells(observed, build_cells(observed, tmp_path / "out"))


def test_a_process_may_run_some_seeds_while_the_ledger_keeps_the_whole_sweep(
    tmp_path, tiny_prepared
):
    """--seed / --backbone split a sweep over machines: only those cells train here, and the
    ledger's sweep file still names every seed and backbone (the results page keeps them)."""
    from clpr.sweep.selection import CellSelection

    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=[{"name": "finetune"}], seeds=[0, 1]))
    only = CellSelection(seeds=[1])
    run_sweep(spec, tmp_path / "out", echo=lambda m: None, threads=1, report=False,
              ledger=tmp_path / "results", only=only)  # fmt: skip
    seed0, seed1 = build_cells(spec, tmp_path / "out")
    assert state(seed0) == "todo" and state(seed1) == "done"
    kept = yaml.safe_load((tmp_path / "results" / "t" / "sweep.yaml").read_text())
    assert kept["seeds"] == [0, 1] and [b["name"] for b in kept["backbones"]] == ["minkloc3d"]
    assert only.narrowed(spec).seeds == [1]
    with pytest.raises(ClprError, match="--seed 7: not in the sweep \\(t\\)"):
        CellSelection(seeds=[7]).check(spec)
    with pytest.raises(ClprError, match="--backbone logg3d: not in the sweep"):
        CellSelection(backbones=["logg3d"]).check(spec)


def test_a_table_finished_on_a_new_machine_may_run_some_of_its_rows_again(tmp_path, tiny_prepared):
    """--row: the rows a claim needs on the new machine; the others keep their records."""
    from clpr.sweep.selection import CellSelection

    methods = [{"name": "finetune", "label": "FT"}, {"name": "kdf", "label": "KDF"}]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=methods, seeds=[0, 1]))
    only = CellSelection(rows=["KDF"], seeds=[1])
    only.check(spec)
    cells = build_cells(only.narrowed(spec), tmp_path / "out")
    assert [(c.method.title(), c.seed) for c in cells] == [("KDF", 1)]
    with pytest.raises(ClprError, match="--row LwF: not in the sweep \\(t\\)"):
        CellSelection(rows=["LwF"]).check(spec)


def test_a_method_row_may_carry_its_own_config_overrides(tmp_path, tiny_prepared):
    methods = [
        {"name": "incloud", "label": "eval"},
        {"name": "incloud", "label": "train", "overrides": ["teacher.mode=train"]},
    ]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=methods))
    cells = {c.method.label: c for c in build_cells(spec, tmp_path / "out")}
    assert cells["eval"].config.teacher.mode == "eval"
    assert cells["train"].config.teacher.mode == "train"
    assert cells["train"].config.optim.epochs == 1  # the sweep's overrides still apply
    assert cells["train"].source is cells["eval"]  # the teacher mode does not change step 1


def test_a_row_override_that_changes_step_1_gets_its_own_step_1(tmp_path, tiny_prepared):
    methods = [
        {"name": "finetune", "label": "fp32"},
        {"name": "finetune", "label": "bf16", "overrides": ["precision=bf16"]},
        {"name": "kdf", "label": "kdf bf16", "overrides": ["precision=bf16"]},
        {"name": "finetune", "label": "lr", "overrides": ["optim.lr=0.01"]},
    ]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=methods))
    cells = {c.method.label: c for c in build_cells(spec, tmp_path / "out")}
    assert cells["fp32"].source is None and cells["bf16"].source is None
    assert cells["lr"].source is None  # the step-1 learning rate differs
    assert cells["kdf bf16"].source is cells["bf16"]


def test_later_steps_schedule_and_curves_do_not_change_step_1(tmp_path, tiny_prepared):
    methods = [
        {"name": "finetune", "label": "short"},
        {
            "name": "kdf",
            "label": "long",  # step 1 as the others' (1 epoch, drop at 30), later steps 3
            "overrides": [
                "optim.initial_epochs=1",
                "optim.initial_milestones=[30]",
                "optim.epochs=3",
                "optim.milestones=[2]",
            ],
        },
        {"name": "kdf", "label": "curves", "overrides": ["eval.curve_every=1"]},
        {"name": "kdf", "label": "own", "overrides": ["optim.initial_epochs=2"]},
    ]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=methods))
    cells = {c.method.label: c for c in build_cells(spec, tmp_path / "out")}
    assert cells["long"].source is cells["short"] and cells["curves"].source is cells["short"]
    assert cells["own"].source is None  # step 1's own epochs differ


@pytest.mark.two_cores
def test_workers_start_a_shared_step_1s_cells_before_its_leader_is_done(
    tmp_path, tiny_prepared, monkeypatch
):
    import clpr.sweep.runner as runner

    monkeypatch.setattr(runner, "STEP_ONE_POLL_S", 0.2)
    overrides = [*SPEC["overrides"], "optim.initial_epochs=1", "optim.epochs=2"]
    spec = load_sweep(_file(tmp_path, tiny_prepared, overrides=overrides))
    assert [c.source is None for c in build_cells(spec, tmp_path / "out")] == [True, False]
    messages = []
    run_sweep(spec, tmp_path / "out", jobs=2, echo=messages.append, threads=1, report=False,
              devices=["5", "7"])  # fmt: skip
    events = [m for m in messages if not m.startswith("[sweep] 0") and "[sweep] 1 done" not in m]
    started = events.index("[sweep] minkloc3d/kdf/seed0: running in a worker")
    assert started < events.index("[sweep] minkloc3d/finetune/seed0: done")
    cells = build_cells(spec, tmp_path / "out")
    assert all(state(c) == "done" for c in cells)
    # each worker was given its own GPU (on a GPU machine: the only one it sees, as cuda:0)
    seen = [{e["visible_devices"] for e in RunFolder(c.folder).step_log().values()} for c in cells]
    assert all(len(s) == 1 for s in seen) and seen[0] | seen[1] == {"5", "7"}


def test_each_worker_gets_its_own_device():
    from clpr.sweep.runner import worker_devices

    assert worker_devices(4, ["0", "1", "2", "3"]) == ["0", "1", "2", "3"]
    assert worker_devices(4, ["0", "1"]) == ["0", "1", "0", "1"]  # two workers per GPU
    assert worker_devices(2, None) == [] and worker_devices(1, ["3"]) == ["3"]
    with pytest.raises(ClprError, match="'cuda:1' is not a GPU index"):
        worker_devices(2, ["cuda:1"])
    # data-parallel cells of 2 processes: each worker gets two GPUs, one per process
    assert worker_devices(2, ["0", "1", "2", "3"], per_cell=2) == ["0,1", "2,3"]


@pytest.mark.two_cores
def test_a_data_parallel_cell_runs_with_the_processes_it_asks_for(tmp_path, tiny_prepared):
    """resources.processes: 2 -> the cell is trained by torchrun with two processes (gloo on the
    CPU), and its step log says so; the table renders from it like any other."""
    path = _file(tmp_path, tiny_prepared, methods=[{"name": "finetune"}],
                 resources={"processes": 2})  # fmt: skip
    spec = load_sweep(path)
    rendered = run_sweep(spec, tmp_path / "out", echo=lambda m: None, threads=1, report=False)
    (cell,) = build_cells(spec, tmp_path / "out")
    assert state(cell) == "done"
    assert {e["processes"] for e in RunFolder(cell.folder).step_log().values()} == {2}
    assert "Fine-tuning" in rendered["methods"] or "finetune" in rendered["methods"]


def test_sweep_runs_renders_and_continues_after_a_kill(tmp_path, tiny_prepared):
    path = _file(tmp_path, tiny_prepared, ledger=str(tmp_path / "results"))
    out = tmp_path / "out"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "clpr.cli",
            "sweep",
            str(path),
            "--out",
            str(out),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    spec = load_sweep(path)
    leader, follower = build_cells(spec, out)
    deadline = time.time() + 300
    while state(leader) != "done" and proc.poll() is None and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)  # mid-sweep: the first cell finished, the second not
    proc.wait()
    assert state(leader) == "done" and state(follower) != "done"
    stamp = (leader.folder / "recall_matrix.json").stat().st_mtime_ns
    ledger = tmp_path / "results" / "t" / "minkloc3d"
    assert not (ledger / "kdf" / "seed0.json").exists()
    messages = []
    rendered = run_sweep(spec, out, echo=messages.append, ledger=tmp_path / "results")
    # recorded as each finished (the leader's record if the kill came before it was written)
    assert all((ledger / row / "seed0.json").is_file() for row in ("finetune", "kdf"))
    assert any("finetune/seed0: finished earlier, skipped" in m for m in messages)
    # the progress line: counts, and an estimate from the finished leader's measured epochs
    line = next(m for m in messages if m.startswith("[sweep] 1 done, 1 running or queued"))
    assert "unknown" not in line and "(from 1 finished cells)" in line
    assert (leader.folder / "recall_matrix.json").stat().st_mtime_ns == stamp
    assert state(follower) == "done"
    scalars = (follower.folder / "scalars.csv").read_text().splitlines()[1:]
    assert scalars and all(line.startswith("2,") for line in scalars)  # step 1 shared
    kdf = json.loads((follower.folder / "metrics.json").read_text())
    table = rendered["methods"]
    assert "| KDF |" in table and f"{kdf['mean_recall_at_1']:.2f}" in table
    assert "unseen" in rendered["generalization"]
    for name in (
        "table-methods.md",
        "table-methods.csv",
        "table-generalization.csv",
        "report/report.html",
    ):
        assert (out / name).is_file(), name


def test_a_claim_on_a_tiny_sweeps_unlevelled_curve_reads_not_levelled(tmp_path, tiny_prepared):
    """A real tiny sweep with learning curves and a claim: its verdict follows the cells'
    curves (5 points in the last third of a 15-epoch step); a rising curve in a record (as a
    step still learning leaves it) turns the claim into "not levelled" on the results page."""
    from clpr.results.ledger import Ledger
    from clpr.results.plateau import levelling

    claim = "mR@1[KDF] >= mR@1[finetune] - 100"  # holds on any numbers
    overrides = SPEC["overrides"] + ["optim.epochs=15", "optim.initial_epochs=1",
                                     "eval.curve_every=1", "eval.curve_environments=current"]
    spec = load_sweep(_file(tmp_path, tiny_prepared, claims=[claim], overrides=overrides))
    ledger = Ledger(tmp_path / "results")
    rendered = run_sweep(spec, tmp_path / "out", echo=lambda m: None, ledger=ledger.root,
                         report=False)  # fmt: skip
    records = [ledger.get("t", "minkloc3d", row, 0) for row in ("finetune", "KDF")]
    states = [levelling(r)[0] for r in records]
    assert states[1] != "unmeasured"  # 15 epochs, a point each: 6 in step 2's last third
    assert states[0] == "unmeasured" or states[0] == "no"  # a 1-epoch step 1 has one point
    expected = "not levelled" if "no" in states else "holds"
    assert f"| {expected} (" in rendered["methods"]  # the claims follow the methods table
    rising = records[1]
    rising.produced["learning_curve"]["2"] = [[e, "campus", 40.0 + e] for e in range(1, 16)]
    ledger.put(rising)
    res = subprocess.run([sys.executable, "-m", "clpr.cli", "results", str(ledger.root)],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "not levelled (1/1 seeds): KDF seed 0 step 2 +5.0" in res.stdout
    assert "| KDF † |" in res.stdout  # its row is marked in the methods table


def test_a_cell_killed_while_its_folder_was_made_is_not_refused_as_changed(
    tmp_path, tiny_prepared
):
    """Killed between writing config.yaml and protocol.yaml (a sweep killed at the wrong
    moment): the config is what decides whether the sweep file changed, and it did not."""
    from clpr.sweep.cells import refuse_changed_cells

    spec = load_sweep(_file(tmp_path, tiny_prepared))
    cells = build_cells(spec, tmp_path / "out")
    follower = cells[1]
    follower.folder.mkdir(parents=True)
    config = follower.config.model_dump(mode="json")
    (follower.folder / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    refuse_changed_cells(spec, cells)  # no protocol.yaml: not an error
    config["optim"]["lr"] = 0.5
    (follower.folder / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    with pytest.raises(ClprError, match="optim.lr: 0.5 there"):
        refuse_changed_cells(spec, cells)


def test_tables_of_a_sweep_with_no_finished_cell_are_well_formed(tmp_path, tiny_prepared):
    spec = load_sweep(_file(tmp_path, tiny_prepared))
    rendered = run_sweep(spec, tmp_path / "out", render_only=True, echo=lambda _: None)
    lines = rendered["generalization"].strip().splitlines()
    assert lines[0] == "| method | minkloc3d unseen R@1 |"  # from the protocol
    assert all(line.count("|") == 3 for line in lines)


def test_sweep_tables_are_printed_unwrapped_when_stdout_is_not_a_terminal(tmp_path, tiny_prepared):
    from typer.testing import CliRunner

    from clpr.cli import app

    long = "a method label long enough to push the Markdown table past eighty columns"
    path = _file(tmp_path, tiny_prepared, methods=[{"name": "finetune", "label": long}],
                 ledger=None)  # fmt: skip
    result = CliRunner().invoke(
        app, ["sweep", str(path), "--out", str(tmp_path / "out"), "--render-only"]
    )
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.startswith("|")]
    assert any(long in row for row in rows)
    assert all(row.endswith("|") for row in rows)  # no row folded mid-way
    assert max(len(row) for row in rows) > 80


def _fake_finished_run(folder, cfg, steps):
    """A run folder as a finished run leaves it (the files reuse looks at)."""
    (folder / "checkpoints").mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg.model_dump(), sort_keys=False))
    protocol = load_protocol(cfg.protocol).model_dump()
    (folder / "protocol.yaml").write_text(yaml.safe_dump(protocol, sort_keys=False))
    for k in range(1, steps + 1):
        (folder / "checkpoints" / f"step_{k}.pt").write_bytes(b"")
    rows = [f"step {k}" for k in range(1, steps + 1)]
    (folder / "recall_matrix.json").write_text(json.dumps({"steps": rows}))


def test_reuse_from_takes_equal_finished_runs_and_step_1_of_another_sweep(tmp_path, tiny_prepared):
    spec = load_sweep(_file(tmp_path, tiny_prepared))
    other = tmp_path / "other"
    theirs = {c.method.name: c for c in build_cells(spec, other)}
    # their KDF spelled its defaults out: the same run as ours ({} params)
    kdf = theirs["kdf"].config.model_copy(deep=True)
    kdf.method.params = {"divergence": "skl", "tau": 0.01}
    _fake_finished_run(theirs["kdf"].folder, kdf, steps=2)
    _fake_finished_run(theirs["finetune"].folder, theirs["finetune"].config, steps=2)
    mine = {
        "methods": [
            {"name": "kdf", "label": "KDF"},
            {"name": "kdf", "params": {"divergence": "kl"}, "label": "KL"},
        ]
    }
    spec = load_sweep(_file(tmp_path, tiny_prepared, **mine))
    spec.reuse_from = [str(other)]
    cells = {c.method.label: c for c in build_cells(spec, tmp_path / "out")}
    assert cells["KDF"].reused and cells["KDF"].folder == theirs["kdf"].folder
    assert state(cells["KDF"]) == "done"
    assert not cells["KL"].reused and cells["KL"].folder.parent.parent.parent.name == "out"
    assert cells["KL"].source is cells["KDF"]  # their step 1, taken from the store
    assert cells["KL"].config.initial_from is None
    lines = commands(spec, tmp_path / "out", tmp_path / "sweep.yaml")
    assert len(lines) == 1 and "# after" in lines[0]  # only KL trains, from their step 1
    # another seed: nothing to reuse, its own step 1
    spec.seeds = [1]
    cells = build_cells(spec, tmp_path / "out")
    assert not any(c.reused for c in cells) and cells[0].source is None
    # a folder of ours that exists is ours, never replaced by theirs
    spec.seeds = [0]
    ours = tmp_path / "out" / "minkloc3d" / "kdf" / "seed0"
    ours.mkdir(parents=True)
    assert not {c.method.label: c for c in build_cells(spec, tmp_path / "out")}["KDF"].reused


def _hand_made(book, cell, step_one="bogus", mr1=10.0, cpu=None):
    """A record with the cell's definition (as if finished here before, its run folder gone;
    ``cpu``: on a machine of that CPU model instead)."""
    from clpr.machine import describe
    from clpr.results.collect import definition_of
    from clpr.results.record import ResultRecord

    protocol = load_protocol(cell.protocol).model_dump()
    definition = definition_of(cell.config.model_dump(), protocol, book.prepared)
    produced = {"environments": ["urban", "campus", "unseen"], "trained": ["urban", "campus"],
                "steps": ["step 1", "step 2"], "recall_at_1": [[mr1, None, None], [mr1] * 3],
                "recall_at_1pct": None}  # fmt: skip
    place = {"sha256": f"{step_one}-{cell.seed}", "place_kind": "triplet", "trained_here": False}
    machine = {**describe("cpu"), "precision": "fp32", **({"cpu": cpu} if cpu else {})}
    steps = [{"step": 2, "train_s": 1.0, **machine}]
    return ResultRecord(book.name_of(cell), definition, produced, place, steps, {})


def test_a_sweep_runs_only_the_cells_its_ledger_lacks_and_re_runs_what_does_not_pair(
    tmp_path, tiny_prepared
):
    from clpr.results.ledger import Ledger
    from clpr.sweep.recorded import SweepLedger

    spec = load_sweep(_file(tmp_path, tiny_prepared, seeds=[0, 1]))
    out, ledger = tmp_path / "out", Ledger(tmp_path / "results")
    cells = {c.name: c for c in build_cells(spec, out)}
    book = SweepLedger(ledger, spec, tiny_prepared)
    # seed 1 finished elsewhere; seed 0's KDF too, but from a step 1 that is not this one
    for name in ("minkloc3d/finetune/seed1", "minkloc3d/kdf/seed1", "minkloc3d/kdf/seed0"):
        ledger.put(_hand_made(book, cells[name], step_one="theirs", mr1=10.0))
    messages = []
    rendered = run_sweep(spec, out, echo=messages.append, ledger=ledger.root, report=False)
    for name in ("minkloc3d/finetune/seed1", "minkloc3d/kdf/seed1"):
        assert f"[sweep] {name}: recorded in the ledger" in " ".join(messages)
        assert not cells[name].folder.exists()  # not trained here
    assert "[sweep] minkloc3d/kdf/seed0: runs again: its record continued from other step-1 " \
           "weights than minkloc3d/finetune/seed0 trained here" in messages  # fmt: skip
    fresh = ledger.get("t", "minkloc3d", "KDF", 0)
    assert fresh.step_one["sha256"] == ledger.get("t", "minkloc3d", "finetune", 0).step_one[
        "sha256"]  # fmt: skip
    assert "| KDF | " in rendered["methods"] and "(seeds [0, 1])" not in rendered["methods"]
    # a cell left to run whose leader is recorded but has no step 1 here: the leader runs again
    from clpr.sweep.recorded import steps_missing

    other = {c.name: c for c in build_cells(spec, tmp_path / "elsewhere")}
    follower = other["minkloc3d/kdf/seed0"]
    assert steps_missing(follower, {"minkloc3d/finetune/seed0"}) == 1
    assert steps_missing(cells["minkloc3d/kdf/seed0"], {"minkloc3d/finetune/seed0"}) == 0
    other["minkloc3d/finetune/seed0"].until_step = 1  # it trains its step 1 again now
    assert steps_missing(follower, {"minkloc3d/finetune/seed0"}) == 0


def test_rerun_elsewhere_trains_again_only_the_cells_recorded_on_another_machine(
    tmp_path, tiny_prepared
):
    """A table begun on another CPU is finished here from this machine's own step 1s; what this
    machine recorded stays, so running the command again trains nothing."""
    from clpr.results.ledger import Ledger
    from clpr.results.machines import machine_of
    from clpr.sweep.recorded import SweepLedger

    spec = load_sweep(_file(tmp_path, tiny_prepared, seeds=[0, 1]))
    out, ledger = tmp_path / "out", Ledger(tmp_path / "results")
    cells = {c.name: c for c in build_cells(spec, out)}
    book = SweepLedger(ledger, spec, tiny_prepared)
    for name in ("minkloc3d/finetune/seed0", "minkloc3d/kdf/seed0"):  # on a CPU now gone
        ledger.put(_hand_made(book, cells[name], step_one="theirs", cpu="Intel Xeon"))
    for name in ("minkloc3d/finetune/seed1", "minkloc3d/kdf/seed1"):  # on this one
        ledger.put(_hand_made(book, cells[name], step_one="ours"))
    messages = []
    run_sweep(spec, out, echo=messages.append, ledger=ledger.root, report=False,
              rerun_elsewhere=True)  # fmt: skip
    for name in ("minkloc3d/finetune/seed0", "minkloc3d/kdf/seed0"):
        assert cells[name].folder.is_dir()  # trained here
    for name in ("minkloc3d/finetune/seed1", "minkloc3d/kdf/seed1"):
        assert not cells[name].folder.exists()
        assert f"[sweep] {name}: recorded in the ledger" in " ".join(messages)
    here = ledger.get("t", "minkloc3d", "KDF", 0)
    assert "Xeon" not in machine_of(here) and here.step_one["sha256"] != "theirs-0"
    assert here.step_one["sha256"] == ledger.get("t", "minkloc3d", "finetune", 0).step_one[
        "sha256"]  # they pair  # fmt: skip
    kept = list((ledger.root / "earlier-machines").glob("intel-xeon-*/t/minkloc3d/*/seed0.json"))
    assert len(kept) == 2  # the records they replaced
    again = []
    run_sweep(spec, out, echo=again.append, ledger=ledger.root, report=False,
              rerun_elsewhere=True)  # fmt: skip
    assert not any("running" in m for m in again)  # resumed: every cell recorded here now
    assert sum(": finished earlier, skipped" in m or "recorded in the ledger" in m
               for m in again) == 4  # fmt: skip


def test_a_cell_reused_from_another_sweep_is_recorded_in_this_sweeps_ledger(
    tmp_path, tiny_prepared
):
    from clpr.results.ledger import Ledger

    first = load_sweep(_file(tmp_path, tiny_prepared, methods=[{"name": "finetune"}]))
    run_sweep(first, tmp_path / "first", echo=lambda line: None, report=False)
    # the sweep file names the sweep it shares cells with; its folder is found beside this one's
    second = load_sweep(_file(tmp_path, tiny_prepared, name="second", reuse_sweeps=["first"]))
    second.reuse_from = second.reused_folders(tmp_path / "second", given=[])  # as `clpr sweep`
    assert second.reuse_from == [str(tmp_path / "first")]
    messages = []
    run_sweep(second, tmp_path / "second", echo=messages.append, ledger=tmp_path / "results",
              report=False)  # fmt: skip
    assert "[sweep] minkloc3d/finetune/seed0: reused from " in " ".join(messages)
    recorded = [m for m in messages if ": recorded -> " in m]
    # recorded before the sweep's own cells train: a sweep spread over sessions has it at once
    assert "finetune/seed0" in recorded[0] and "kdf/seed0" in recorded[1]
    reused = Ledger(tmp_path / "results").get("second", "minkloc3d", "finetune", 0)
    assert reused is not None and reused.cell.sweep == "second"  # its table reads it
    trained = Ledger(tmp_path / "results").get("second", "minkloc3d", "KDF", 0)
    assert trained.step_one["sha256"] == reused.step_one["sha256"]  # KDF began at its step 1


def test_a_cell_another_sweep_recorded_is_copied_from_its_record_not_trained(
    tmp_path, tiny_prepared
):
    from clpr.results.ledger import Ledger
    from clpr.sweep.recorded import SweepLedger

    ledger = Ledger(tmp_path / "results")
    first = load_sweep(_file(tmp_path, tiny_prepared, name="first"))
    book = SweepLedger(ledger, first, tiny_prepared)
    for cell in build_cells(first, tmp_path / "first"):  # finished on a machine now gone
        ledger.put(_hand_made(book, cell, mr1=12.5))
    second = load_sweep(_file(tmp_path, tiny_prepared, name="second"))
    messages = []
    rendered = run_sweep(second, tmp_path / "second", echo=messages.append, ledger=ledger.root,
                         report=False)  # fmt: skip
    for cell in build_cells(second, tmp_path / "second"):
        assert not cell.folder.exists()  # nothing trained here
        copy = ledger.get("second", "minkloc3d", cell.method.title(), 0)
        row = cell.method.title().lower()
        assert copy.notes["copied_from"] == f"first/minkloc3d/{row}/seed0.json"
        original = ledger.get("first", "minkloc3d", cell.method.title(), 0)
        assert copy.cell.sweep == "second" and copy.produced == original.produced
        assert copy.definition_sha256 == original.definition_sha256
    assert any("recorded in the ledger by another sweep (first/minkloc3d/kdf/seed0.json)" in m
               for m in messages)  # fmt: skip
    assert "| KDF | " in rendered["methods"] and "12.50" in rendered["methods"]
    # a cell of another definition (here: another schedule) is not theirs
    other = load_sweep(_file(tmp_path, tiny_prepared, name="third",
                             overrides=SPEC["overrides"] + ["optim.lr=0.5"]))  # fmt: skip
    cell = build_cells(other, tmp_path / "third")[0]
    assert SweepLedger(ledger, other, tiny_prepared).adopt(cell) is None
    assert ledger.get("third", "minkloc3d", cell.method.title(), 0) is None


def _two_sweeps(tmp_path, prepared):
    """A ledger, sweeps "first" and "second" of one file, and their cells by row title."""
    from clpr.results.ledger import Ledger

    first = load_sweep(_file(tmp_path, prepared, name="first"))
    second = load_sweep(_file(tmp_path, prepared, name="second"))
    theirs = {c.method.title(): c for c in build_cells(first, tmp_path / "first")}
    ours = {c.method.title(): c for c in build_cells(second, tmp_path / "second")}
    return Ledger(tmp_path / "results"), first, second, theirs, ours


def test_another_sweeps_record_is_copied_only_when_it_pairs_with_this_sweeps_step_one(
    tmp_path, tiny_prepared
):
    from clpr.results.ledger import Ledger
    from clpr.sweep.recorded import SweepLedger

    ledger, first, second, theirs, ours = _two_sweeps(tmp_path, tiny_prepared)
    book = SweepLedger(ledger, second, tiny_prepared)
    ledger.put(_hand_made(book, ours["finetune"], step_one="ours"))  # this sweep's step 1
    ledger.put(_hand_made(SweepLedger(ledger, first, tiny_prepared), theirs["KDF"],
                          step_one="theirs"))  # fmt: skip
    assert book.adopt(ours["KDF"]) is None  # it would not pair with finetune's record
    assert "first/minkloc3d/kdf/seed0.json continued from step 1 theirs-0" in book.unpaired[
        ours["KDF"].name]  # fmt: skip
    assert ledger.get("second", "minkloc3d", "KDF", 0) is None
    # with nothing recorded here, the step-1 weights on this machine decide
    fresh = SweepLedger(Ledger(tmp_path / "other"), second, tiny_prepared)
    fresh.ledger.put(_hand_made(SweepLedger(fresh.ledger, first, tiny_prepared), theirs["KDF"],
                                step_one="theirs"))  # fmt: skip
    assert fresh.adopt(ours["KDF"], step_one_here=lambda: "here-0") is None
    copy = fresh.adopt(ours["KDF"], step_one_here=lambda: "theirs-0")
    assert copy is not None and copy.cell.sweep == "second"
    # and a record that pairs is copied
    ledger.put(_hand_made(SweepLedger(ledger, first, tiny_prepared), theirs["KDF"],
                          step_one="ours"))  # fmt: skip
    book = SweepLedger(ledger, second, tiny_prepared)
    assert book.adopt(ours["KDF"]).step_one["sha256"] == "ours-0"


def test_another_sweeps_record_from_another_machine_is_not_copied_and_says_both(
    tmp_path, tiny_prepared
):
    from clpr.results.machines import machine_of
    from clpr.sweep.recorded import SweepLedger

    ledger, first, second, theirs, ours = _two_sweeps(tmp_path, tiny_prepared)
    elsewhere = _hand_made(SweepLedger(ledger, first, tiny_prepared), theirs["KDF"],
                           step_one="s", cpu="Intel Xeon")  # fmt: skip
    ledger.put(elsewhere)
    book = SweepLedger(ledger, second, tiny_prepared)
    assert book.adopt(ours["KDF"], step_one_here=lambda: "s-0") is None  # nothing recorded here
    why = book.unpaired[ours["KDF"].name]
    assert "first/minkloc3d/kdf/seed0.json ran on Intel Xeon" in why
    assert f"this sweep's cells on {machine_of(_hand_made(book, ours['KDF']))}" in why
    # where this sweep's records of the seed are from that machine, the copy pairs with them
    ledger.put(_hand_made(book, ours["finetune"], step_one="s", cpu="Intel Xeon"))
    book = SweepLedger(ledger, second, tiny_prepared)
    assert book.adopt(ours["KDF"], step_one_here=lambda: None).cell.sweep == "second"


def test_a_run_reused_from_another_machine_is_refused_in_one_line(tmp_path, tiny_prepared):
    from clpr.results.ledger import Ledger
    from clpr.sweep.recorded import SweepLedger

    spec = load_sweep(_file(tmp_path, tiny_prepared))
    ledger = Ledger(tmp_path / "results")
    out = tmp_path / "out"
    run_sweep(spec, out, echo=lambda m: None, ledger=ledger.root, report=False)
    cells = {c.method.title(): c for c in build_cells(spec, out)}
    book = SweepLedger(ledger, spec, tiny_prepared)
    kept = ledger.get("t", "minkloc3d", "finetune", 0)
    kept.steps = [{**s, "cpu": "Intel Xeon"} for s in kept.steps]  # its seed's cells ran there
    ledger.put(kept)
    ledger.path("t", "minkloc3d", "KDF", 0).unlink()
    cell = dataclasses.replace(cells["KDF"], reused=True)
    with pytest.raises(ClprError) as exc:
        SweepLedger(ledger, spec, tiny_prepared).put(cell)
    text = str(exc.value)
    assert f"{cells['KDF'].folder} (reused for minkloc3d/kdf/seed0) ran on " in text
    assert "seed-0 cells on Intel Xeon" in text and "\n" not in text
    assert book.put(cells["KDF"]).is_file()  # trained here: recorded (a table may move machine)


def test_a_row_on_its_own_protocol_is_the_joint_bound_of_the_table(tmp_path, tiny_prepared):
    from clpr.results.ledger import Ledger

    rows = [{"name": "kdf", "label": "KDF"},
            {"name": "joint", "protocol": TINY_JOINT, "label": "Joint"}]  # fmt: skip
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=rows,
                            claims=["mR@1[KDF] >= mR@1[Joint] - 100"]))  # fmt: skip
    kdf, joint = build_cells(spec, tmp_path / "out")
    assert joint.protocol == TINY_JOINT and joint.total_steps == 1 and kdf.total_steps == 2
    assert joint.source is None and kdf.source is None  # joint's one step is not KDF's step 1
    rendered = run_sweep(spec, tmp_path / "out", echo=lambda line: None,
                         ledger=tmp_path / "results", report=False)  # fmt: skip
    record = Ledger(tmp_path / "results").get("t", "minkloc3d", "Joint", 0)
    assert record.definition["protocol"]["name"] == "tiny-joint"
    assert len(record.produced["steps"]) == 1 and state(joint) == "done"
    assert "| Joint | " in rendered["methods"] and "holds (1/1 seeds)" in rendered["methods"]
    other = load_sweep(_file(tmp_path, tiny_prepared, methods=[
        {"name": "joint", "protocol": "synth-joint", "label": "Joint"}]))  # fmt: skip
    with pytest.raises(ClprError, match="row 'Joint' has protocol 'synth-joint', which reads "
                                        "other prepared data"):  # fmt: skip
        build_cells(other, tmp_path / "other")


def test_a_worker_stops_when_its_sweep_process_is_killed(tmp_path):
    """A sweep killed with SIGKILL leaves no worker training on (holding its cell's lock)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import multiprocessing as mp, sys, time\n"
        "from clpr.sweep.cells import exit_with_parent\n"
        "def worker(parent):\n"
        "    exit_with_parent(parent, poll_s=0.1)\n"
        "    time.sleep(120)\n"
        "if __name__ == '__main__':\n"
        "    import os\n"
        "    p = mp.get_context('spawn').Process(target=worker, args=(os.getpid(),))\n"
        "    p.start(); print(p.pid, flush=True); time.sleep(120)\n"
    )
    (tmp_path / "sweep_like.py").write_text(script)
    parent = subprocess.Popen([sys.executable, "sweep_like.py"], cwd=tmp_path,
                              stdout=subprocess.PIPE, text=True)  # fmt: skip
    child = int(parent.stdout.readline())
    os.kill(child, 0)  # running
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.time() + 20
    while time.time() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        try:  # reaped by init, or a zombie of ours: either way not training
            if open(f"/proc/{child}/stat").read().split()[2] == "Z":
                break
        except FileNotFoundError:
            break
        time.sleep(0.1)
    else:
        os.kill(child, signal.SIGKILL)
        raise AssertionError("the worker outlived its sweep process")


def test_a_row_that_differs_only_in_fusion_takes_its_twins_steps(tmp_path, tiny_prepared):
    """Table V's rows with and without fusion train the same model: the second row's cell
    takes the first's steps from the store and evaluates them instead of training, and is
    recorded with the first's training."""
    from clpr.results.ledger import Ledger

    rows = [
        {"name": "kdf", "params": {"fusion": False}, "label": "RKD + DKD"},
        {"name": "kdf", "label": "KDF"},
        {"name": "kdf", "params": {"tau": 0.05}, "label": "KDF tau"},  # trains: another L_RKD
    ]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=rows))
    plain, fused, other = build_cells(spec, tmp_path / "out")
    assert fused.source is plain and fused.takes_every_step and fused.shared_steps == 2
    assert fused.config.steps_from is None and fused.config.initial_from is None
    assert other.source is plain and other.shared_steps == 1 and not other.takes_every_step
    assert commands(spec, tmp_path / "out", tmp_path / "s.yaml")[1].endswith(
        f"# after {plain.folder} has finished"
    )
    run_sweep(spec, tmp_path / "out", echo=lambda line: None, ledger=tmp_path / "results",
              report=False)  # fmt: skip
    assert not RunFolder(fused.folder).train_seconds_per_step()  # no epoch trained
    assert RunFolder(plain.folder).train_seconds_per_step()
    taken = [e["taken_from"] for e in RunFolder(fused.folder).step_log().values()]
    assert len(taken) == 2 and all(t.startswith("store ") for t in taken)
    records = Ledger(tmp_path / "results")
    twin, trained = (records.get("t", "minkloc3d", row, 0) for row in ("KDF", "RKD + DKD"))
    assert twin.step_one["sha256"] == trained.step_one["sha256"]
    assert twin.definition["method"]["params"]["fusion"]
    assert not trained.definition["method"]["params"]["fusion"]
    assert twin.produced["steps_of"]["definition_sha256"] == trained.definition_sha256
    assert not twin.step_one["trained_here"] and trained.step_one["trained_here"]


def test_a_recorded_source_lost_with_its_machine_trains_only_the_steps_others_take_again(
    tmp_path, tiny_prepared
):
    from clpr.results.ledger import Ledger
    from clpr.run import RunFolder

    spec = load_sweep(_file(tmp_path, tiny_prepared))
    ledger = Ledger(tmp_path / "results")
    run_sweep(spec, tmp_path / "first", echo=lambda m: None, ledger=ledger.root, report=False)
    leader = ledger.get("t", "minkloc3d", "finetune", 0)
    # another machine: no run folders, the follower not recorded yet
    ledger.path("t", "minkloc3d", "KDF", 0).unlink()
    messages = []
    out = tmp_path / "second"
    run_sweep(spec, out, echo=messages.append, ledger=ledger.root, report=False)
    cells = {c.name: c for c in build_cells(spec, out)}
    folder = RunFolder(cells["minkloc3d/finetune/seed0"].folder)
    assert "[sweep] minkloc3d/finetune/seed0: trains its step 1 again: minkloc3d/kdf/seed0 " \
           "needs it, and it is not on this machine" in messages  # fmt: skip
    assert folder.has_step(1) and not folder.has_step(2)  # step 1 only, its record stands
    # the store beside both sweep folders still held it: taken, not trained
    assert folder.step_log()[1]["taken_from"].startswith("store ")
    assert state(cells["minkloc3d/finetune/seed0"]) == "partial"
    assert ledger.get("t", "minkloc3d", "finetune", 0) == leader
    assert not any("runs again" in m for m in messages)  # the same step-1 weights
    follower = ledger.get("t", "minkloc3d", "KDF", 0)
    assert follower.step_one["sha256"] == leader.step_one["sha256"]
    # a step 1 trained again to other weights (other code, another CPU) than the records of
    # it continued from: no cell starts from it, it would pair with none of them
    ledger.put(dataclasses.replace(leader, step_one={**leader.step_one, "sha256": "other"}))
    ledger.path("t", "minkloc3d", "KDF", 0).unlink()
    with pytest.raises(ClprError, match=r"minkloc3d/finetune/seed0: its step 1 trained here "
                       r"\(\w{12}\) is not the one 1 recorded cells continued from \(other: "
                       r"minkloc3d/finetune/seed0\), so minkloc3d/kdf/seed0 would not pair"):
        run_sweep(spec, tmp_path / "third", echo=lambda m: None, ledger=ledger.root, report=False)
    assert not ledger.path("t", "minkloc3d", "KDF", 0).exists()
    assert not (tmp_path / "third" / "minkloc3d" / "kdf").exists()  # not started


def test_a_source_run_again_for_others_has_its_own_source_train_the_step_it_takes(
    tmp_path, tiny_prepared
):
    """Another machine, nothing on disk: the fused row is not recorded, so the row whose every
    step it takes runs again; that row takes fine-tuning's step 1, so fine-tuning (recorded)
    trains its step 1 again, and the new records pair with fine-tuning's."""
    from clpr.results.ledger import Ledger

    rows = [
        {"name": "finetune", "label": "Fine-tuning"},
        {"name": "kdf", "params": {"fusion": False}, "label": "RKD + DKD"},
        {"name": "kdf", "label": "KDF"},
    ]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=rows))
    ft, plain, fused = build_cells(spec, tmp_path / "first")
    assert (plain.source, plain.shared_steps, fused.source) == (ft, 1, plain)
    ledger = Ledger(tmp_path / "results")
    run_sweep(spec, tmp_path / "first", echo=lambda m: None, ledger=ledger.root, report=False)
    shutil.rmtree(tmp_path / "steps")
    ledger.path("t", "minkloc3d", "KDF", 0).unlink()
    messages = []
    run_sweep(spec, tmp_path / "second", echo=messages.append, ledger=ledger.root, report=False)
    assert "[sweep] minkloc3d/rkd---dkd/seed0: runs again: minkloc3d/kdf/seed0 takes its " \
           "steps, which are not on this machine" in messages  # fmt: skip
    assert "[sweep] minkloc3d/fine-tuning/seed0: trains its step 1 again: " \
           "minkloc3d/rkd---dkd/seed0 needs it, and it is not on this machine" in messages
    step_one = {ledger.get("t", "minkloc3d", row, 0).step_one["sha256"] for row in
                ("Fine-tuning", "RKD + DKD", "KDF")}  # fmt: skip
    assert len(step_one) == 1


def test_a_pool_refusing_a_cell_says_so_at_once_and_records_the_running_cells_first(
    tmp_path, tiny_prepared, monkeypatch
):
    from clpr.sweep import runner

    monkeypatch.setattr(runner, "STEP_ONE_POLL_S", 0.5)
    spec = load_sweep(_file(tmp_path, tiny_prepared, seeds=[0, 1], order="row"))
    cells = build_cells(spec, tmp_path / "out")
    leaders = [c for c in cells if c.source is None]
    refused = next(c for c in cells if c.source is leaders[0])
    events = []

    def starting(cell):
        if cell is refused:
            events.append(("refused", {c.name for c in leaders if state(c) != "done"}))
            raise ClprError(f"{cell.name}: refused")

    with pytest.raises(ClprError, match=r"kdf/seed0: refused"):
        runner._run_all([*leaders, refused], spec, str(tiny_prepared), 3, events.append,
                        threads=1, starting=starting,
                        finished=lambda c: events.append(("recorded", c.name)))  # fmt: skip
    said, still_running = next(e for e in events if isinstance(e, tuple) and e[0] == "refused")
    assert still_running  # refused while a leader was still training
    at = events.index((said, still_running))
    assert any(isinstance(m, str) and m.startswith("[sweep] stopping: ") for m in events[at:])
    recorded = [e for e in events[at:] if isinstance(e, tuple) and e[0] == "recorded"]
    assert still_running <= {e[1] for e in recorded}  # they finished, then were recorded
    assert not refused.folder.exists()


def test_sweep_progress_lines_keep_their_prefix(capsys):
    from clpr.cli import echo_plain

    echo_plain("[sweep] minkloc3d/kdf/seed0: running")
    assert "[sweep] minkloc3d/kdf/seed0: running" in capsys.readouterr().out


def test_kdf_without_its_losses_takes_the_steps_of_base(tmp_path, tiny_prepared):
    """KDF without L_RKD and L_DKD trains as Base (replaying fine-tuning): Table V's Base +
    fusion row evaluates Base's steps instead of training them again."""
    rows = [
        {"name": "finetune", "params": {"replay": True}, "label": "Base"},
        {"name": "kdf", "params": {"dkd": False}, "label": "Base + RKD + fusion"},
        {"name": "kdf", "params": {"rkd": False, "dkd": False}, "label": "Base + fusion"},
        {"name": "finetune", "label": "Fine-tuning"},  # no replay: trains otherwise
    ]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=rows))
    base, rkd, fused, plain = build_cells(spec, tmp_path / "out")
    assert fused.source is base and fused.takes_every_step and fused.config.steps_from is None
    assert rkd.source is base and not rkd.takes_every_step
    assert plain.source is base and plain.shared_steps == 1
    # the variants built on KDF keep terms (or a place loss) of their own: not Base
    from clpr.methods.base import build_method

    off = {"rkd": False, "dkd": False}
    for variant in ("kdf-plus", "kdf-compact", "kdf-c"):
        assert build_method(variant, off).trains_as() is None, variant
    assert build_method("kdf", off).trains_as() == ("finetune", {"replay": True})


def test_a_source_run_again_only_for_its_steps_runs_just_before_the_cell_that_takes_them():
    from types import SimpleNamespace

    from clpr.sweep.runner import when_needed

    def cell(name, source=None):
        return SimpleNamespace(name=name, source=source)

    base = cell("base")
    kdf = cell("kdf", base)  # recorded: runs again for kdf-no-fusion's sake
    rkd = cell("rkd", base)
    dkd = cell("dkd", base)
    no_fusion = cell("kdf-no-fusion", kdf)  # every step of kdf
    follower = cell("after-kdf", kdf)
    order = when_needed([base, kdf, rkd, dkd, no_fusion], {"kdf"})
    assert [c.name for c in order] == ["base", "rkd", "dkd", "kdf", "kdf-no-fusion"]
    order = when_needed([kdf, rkd, follower, no_fusion], {"kdf"})  # its step 1 is needed first
    assert [c.name for c in order] == ["rkd", "kdf", "after-kdf", "kdf-no-fusion"]
    assert when_needed([base, kdf], {"kdf"}) == [base, kdf]


def test_recorded_cells_on_a_twins_steps_run_again_when_the_twin_retrains_to_other_results(
    tmp_path, tiny_prepared
):
    from clpr.results.ledger import Ledger

    rows = [
        {"name": "kdf", "params": {"fusion": False}, "label": "RKD + DKD"},
        {"name": "kdf", "label": "KDF"},
        {"name": "kdf", "params": {"fusion": True}, "label": "KDF again"},  # a second evaluation
    ]
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=rows))
    cells = build_cells(spec, tmp_path / "first")
    assert all(c.source is cells[0] and c.takes_every_step for c in cells[1:])
    ledger = Ledger(tmp_path / "results")
    run_sweep(spec, tmp_path / "first", echo=lambda m: None, ledger=ledger.root, report=False)
    # another machine: no folders, no store of trained steps; one evaluation not recorded, the
    # twin's record from other bits
    shutil.rmtree(tmp_path / "steps")
    ledger.path("t", "minkloc3d", "KDF again", 0).unlink()
    twin = ledger.get("t", "minkloc3d", "RKD + DKD", 0)
    other = {**twin.produced, "mean_recall_at_1": twin.produced["mean_recall_at_1"] + 1.0}
    ledger.put(dataclasses.replace(twin, produced=other))
    messages = []
    run_sweep(spec, tmp_path / "second", echo=messages.append, ledger=ledger.root, report=False)
    assert "[sweep] minkloc3d/rkd---dkd/seed0: runs again: minkloc3d/kdf-again/seed0 takes " \
           "its steps, which are not on this machine" in messages  # fmt: skip
    assert "[sweep] minkloc3d/kdf/seed0: runs again: minkloc3d/rkd---dkd/seed0, whose every step " \
           "it takes, trained here to other results than the record it took them from" in messages
    assert ledger.get("t", "minkloc3d", "RKD + DKD", 0).produced == twin.produced
    # the same bits again (a third machine): nothing recorded needs its evaluation redone
    shutil.rmtree(tmp_path / "steps")
    ledger.path("t", "minkloc3d", "KDF again", 0).unlink()
    messages.clear()
    run_sweep(spec, tmp_path / "third", echo=messages.append, ledger=ledger.root, report=False)
    assert not any("runs again: its twin" in m for m in messages)


def test_a_recorded_cell_training_its_step_1_again_counts_as_running_not_done(tmp_path):
    from types import SimpleNamespace

    from clpr.sweep.runner import progress_line

    def cell(name):
        return SimpleNamespace(name=name, source=None, takes_every_step=False,
                               folder=tmp_path / name, total_steps=4)  # fmt: skip

    cells = [cell("base"), cell("kdf"), cell("lwf")]
    line = progress_line(cells, running={"base"}, recorded=frozenset({"base", "kdf"}))
    assert line.startswith("[sweep] 1 done, 1 running or queued, 1 left")


def test_a_sweep_takes_the_step_1_of_a_folder_it_reuses_from_the_store(tmp_path, tiny_prepared):
    """The steps of the folders a sweep reuses go into its store before it runs: its KDF takes
    fine-tuning's step 1 trained by another sweep (on another disk, with another store) and
    trains only step 2, to the weights of KDF trained whole; the entry names that trainer."""
    import torch

    first = tmp_path / "x" / "first"
    theirs = load_sweep(_file(tmp_path, tiny_prepared, methods=[{"name": "finetune"}]))
    run_sweep(theirs, first, echo=lambda m: None, report=False)
    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=[{"name": "kdf", "label": "KDF"}]))
    spec.reuse_from = [str(first)]
    messages = []
    run_sweep(spec, tmp_path / "y" / "second", echo=messages.append, report=False)
    assert any("trained steps of existing run folders kept in" in m for m in messages)
    kdf = build_cells(spec, tmp_path / "y" / "second")[0]
    taken = RunFolder(kdf.folder).step_log()
    assert taken[1]["taken_from"].startswith("store ") and "taken_from" not in taken[2]
    entry = json.loads((Path(taken[1]["taken_from"].removeprefix("store ")) / "entry.json")
                       .read_text())  # fmt: skip
    assert entry["trained_by"]["folder"] == str((first / "minkloc3d/finetune/seed0").resolve())
    whole = load_sweep(_file(tmp_path, tiny_prepared, methods=[{"name": "kdf", "label": "KDF"}]))
    whole.share_initial = False  # no store: trains both steps
    run_sweep(whole, tmp_path / "z" / "whole", echo=lambda m: None, report=False)
    mine = RunFolder(kdf.folder).load_step(2).model
    trained = RunFolder(tmp_path / "z/whole/minkloc3d/kdf/seed0").load_step(2).model
    assert all(torch.equal(mine[k], trained[k]) for k in mine)
    assert not (tmp_path / "z" / "steps").exists()


def test_retired_sweep_options_say_what_to_write_instead(monkeypatch, capsys, tmp_path):
    from conftest import cli_refused

    err = cli_refused(monkeypatch, capsys, ["sweep", "s.yaml", "--no-ledger"])
    assert "write `ledger: null` in the sweep file" in err
    err = cli_refused(monkeypatch, capsys, ["sweep", "s.yaml", "--threads=2"])
    assert "resources: {threads: N}" in err


def test_seeding_the_store_skips_folders_whose_logged_keys_are_kept(tmp_path, tiny_prepared,
                                                                     monkeypatch):  # fmt: skip
    """A run with a store logs each step's key: seeding then hashes no data for its folder."""
    from clpr.run.step_store import StepStore
    from clpr.sweep import store_seeding

    spec = load_sweep(_file(tmp_path, tiny_prepared, methods=[{"name": "finetune"}]))
    run_sweep(spec, tmp_path / "out", echo=lambda m: None, report=False)
    store = StepStore(tmp_path / "steps")
    folder = build_cells(spec, tmp_path / "out")[0].folder
    assert all(e.get("step_key") for e in RunFolder(folder).step_log().values())
    monkeypatch.setattr(store_seeding, "load_environments", lambda *a: 1 / 0)  # never called
    assert store_seeding.keep_steps_of(store, [folder]) == 0
    # a store lacking those keys: the folder is keyed from its data, and its steps kept
    other = StepStore(tmp_path / "other")
    monkeypatch.undo()
    assert store_seeding.keep_steps_of(other, [folder]) == 2
