"""The store of trained steps: a run takes every step whose key is there and trains (then keeps)
the others, ending exactly as a run that trained everything; keys hash what fixes the weights
and nothing else; a bad entry is refused in one line."""

import json

import numpy as np
import pytest
import torch
from conftest import TINY_2STEP, tiny_config

from clpr.engine.environments import load_environments
from clpr.engine.step_keys import data_of, step_keys
from clpr.engine.train import run_protocol
from clpr.errors import ClprError
from clpr.protocol import load_protocol
from clpr.run import RunFolder
from clpr.run.step_store import StepStore

HERE = {"cpu": "a CPU", "cpu_flags": ["avx2"], "kernels": "AVX2", "gpu": None,
        "precision": "fp32"}


def _run(tiny_prepared, folder, *overrides, store=None):
    cfg = tiny_config(*overrides)
    protocol = load_protocol(TINY_2STEP)
    return run_protocol(cfg, protocol, tiny_prepared, folder, progress=False, store=store)


def _weights(folder, step):
    return RunFolder(folder).load_step(step).model


def _same_weights(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def _recall(folder):
    """The recall matrix unrounded (recall_matrix.json rounds it)."""
    return np.array(RunFolder(folder).load_step(2).recall, dtype=float)


def _taken(folder) -> dict[int, str | None]:
    return {s: e.get("taken_from") for s, e in RunFolder(folder).step_log().items()}


def _keys(tiny_prepared, *overrides, place_kind="triplet"):
    cfg = tiny_config(*overrides)
    protocol = load_protocol(TINY_2STEP)
    envs = load_environments(protocol, tiny_prepared)
    data = data_of(protocol, envs)
    return [key for key, _ in step_keys(cfg, place_kind, protocol, data, HERE)]


def test_a_run_takes_every_stored_step_and_ends_as_the_run_that_trained_them(
    tiny_prepared, tmp_path
):
    store = StepStore(tmp_path / "steps")
    first = _run(tiny_prepared, tmp_path / "a", "method.name=finetune", store=store)
    assert len(store.keys()) == 2  # one entry per step, kept by the run that trained it
    entry = store.entry(store.keys()[0])
    assert entry["trained_by"]["folder"] == str((tmp_path / "a").resolve())
    second = _run(tiny_prepared, tmp_path / "b", "method.name=finetune", store=store)
    np.testing.assert_array_equal(first, second)
    for step in (1, 2):
        assert _same_weights(_weights(tmp_path / "a", step), _weights(tmp_path / "b", step))
    taken = _taken(tmp_path / "b")
    assert all(origin and origin.startswith("store ") for origin in taken.values())
    assert RunFolder(tmp_path / "b").train_seconds_per_step() == {}  # no epoch trained
    assert all(origin is None for origin in _taken(tmp_path / "a").values())


def test_a_method_sharing_step_1_trains_only_step_2_and_equals_it_trained_whole(
    trained_run, tiny_prepared, tmp_path
):
    store = StepStore(tmp_path / "steps")
    _run(tiny_prepared, tmp_path / "ft", "method.name=finetune", store=store)
    shared = _run(tiny_prepared, tmp_path / "kdf", "method.name=kdf", store=store)
    whole = trained_run("method.name=kdf")
    np.testing.assert_array_equal(shared, _recall(whole))
    assert _same_weights(_weights(tmp_path / "kdf", 2), _weights(whole, 2))
    taken = _taken(tmp_path / "kdf")
    assert taken[1].startswith("store ") and taken[2] is None
    assert len(store.keys()) == 3  # step 1, fine-tuning's step 2, KDF's step 2
    # its record names step 1 as not trained here and reads step 1's data from its trainer
    from clpr.results.collect import data_of, step_one_of

    one = step_one_of(tmp_path / "kdf", RunFolder(tmp_path / "kdf").config_data())
    assert not one["trained_here"]
    data = data_of(RunFolder(tmp_path / "kdf"), 2)
    assert data["1"] == data_of(RunFolder(tmp_path / "ft"), 2)["1"]


def test_a_fused_row_takes_every_step_of_the_row_without_fusion(
    trained_run, tiny_prepared, tmp_path
):
    """KDF's fusion only evaluates: KDF with and without it share every key; each evaluates the
    shared steps with its own method (the recall of KDF trained whole)."""
    store = StepStore(tmp_path / "steps")
    _run(tiny_prepared, tmp_path / "plain", "method.name=kdf", "method.params={fusion: false}",
         store=store)  # fmt: skip
    fused = _run(tiny_prepared, tmp_path / "fused", "method.name=kdf", store=store)
    whole = trained_run("method.name=kdf")
    np.testing.assert_array_equal(fused, _recall(whole))
    assert all(o.startswith("store ") for o in _taken(tmp_path / "fused").values())
    assert not np.array_equal(fused, _recall(tmp_path / "plain"))  # fusion did act at step 2


def test_a_policy_run_chooses_again_from_a_stored_random_step_1(tiny_prepared, tmp_path):
    store = StepStore(tmp_path / "steps")
    _run(tiny_prepared, tmp_path / "random", "method.name=kdf", store=store)
    policy = ("method.name=kdf", "memory.policy=loss_aware")
    shared = _run(tiny_prepared, tmp_path / "shared", *policy, store=store)
    whole = _run(tiny_prepared, tmp_path / "whole", *policy)
    np.testing.assert_array_equal(shared, whole)
    mine, theirs = (RunFolder(tmp_path / f).load_step(2).memory for f in ("shared", "whole"))
    assert mine == theirs
    assert _taken(tmp_path / "shared")[1].startswith("store ")
    # a policy's own step 1 is kept under its own key: a random-policy run does not take it
    own = StepStore(tmp_path / "own")
    _run(tiny_prepared, tmp_path / "policy-first", *policy, store=own)
    _run(tiny_prepared, tmp_path / "random-after", "method.name=kdf", store=own)
    assert _taken(tmp_path / "random-after")[1] is None


def test_keys_hash_what_fixes_the_weights_and_nothing_else(tiny_prepared):
    base = _keys(tiny_prepared, "method.name=kdf")
    # observing, evaluation-only and where-it-runs settings share every key
    assert _keys(tiny_prepared, "method.name=kdf", "eval.curve_every=1") == base
    assert _keys(tiny_prepared, "method.name=kdf", "method.params={fusion: false}") == base
    assert _keys(tiny_prepared, "method.name=kdf", "checkpoint.every_epochs=1") == base
    # another method shares step 1 only; another place loss, seed or rate shares nothing
    other = _keys(tiny_prepared, "method.name=finetune")
    assert other[0] == base[0] and other[1] != base[1]
    assert _keys(tiny_prepared, "method.name=kdf", place_kind="contrastive")[0] != base[0]
    assert _keys(tiny_prepared, "method.name=kdf", "seed=1")[0] != base[0]
    assert _keys(tiny_prepared, "method.name=kdf", "optim.lr=0.01")[0] != base[0]
    # step 2's key chains step 1's: a later step never pairs with another step 1
    assert len(set(base)) == 2
    # another CPU's kernels or precision trains other weights: other keys
    cfg = tiny_config("method.name=kdf")
    protocol = load_protocol(TINY_2STEP)
    data = data_of(protocol, load_environments(protocol, tiny_prepared))
    for other in ({**HERE, "kernels": "AVX512"}, {**HERE, "precision": "bf16"}):
        assert step_keys(cfg, "triplet", protocol, data, other)[0][0] != base[0]


def test_keys_follow_the_data_content_not_its_path(tiny_prepared, tmp_path):
    import shutil

    copy = tmp_path / "prepared"
    shutil.copytree(tiny_prepared, copy)
    assert _keys(copy, "method.name=kdf") == _keys(tiny_prepared, "method.name=kdf")
    protocol = load_protocol(TINY_2STEP)
    envs = load_environments(protocol, tiny_prepared)
    first = protocol.steps[0].train[0]
    envs[first].clouds = envs[first].clouds + np.float32(1e-3)  # other scans, same shape
    cfg = tiny_config("method.name=kdf")
    moved = [k for k, _ in step_keys(cfg, "triplet", protocol, data_of(protocol, envs), HERE)]
    assert moved[0] != _keys(tiny_prepared, "method.name=kdf")[0]


def test_a_bad_entry_is_refused_naming_its_file(tmp_path):
    from conftest import tiny_checkpoint

    store = StepStore(tmp_path / "steps")
    key = "a" * 64
    assert store.put(key, {"step": 1}, tiny_checkpoint(), {"folder": "x", "step": 1})
    assert not store.put(key, {"step": 1}, tiny_checkpoint(), {"folder": "y", "step": 1})
    assert store.entry(key)["trained_by"]["folder"] == "x"  # the first writer's, kept
    (store.path(key) / StepStore.STEP).write_bytes(b"truncated")
    with pytest.raises(ClprError, match=r"step\.pt"):
        store.load(key)
    (store.path(key) / StepStore.ENTRY).write_text(json.dumps({"inputs": {}}))
    with pytest.raises(ClprError, match=r"entry\.json: not a step-store entry"):
        store.entry(key)
    with pytest.raises(ClprError, match="not a step key"):
        store.path("../elsewhere")
    assert [p.name for p in (tmp_path / "steps").iterdir()] == [key]  # no partial folders


def test_train_takes_a_store_on_the_command_line(tiny_prepared, tmp_path, monkeypatch):
    from clpr.cli import main

    args = ["train", "--protocol", TINY_2STEP, "--prepared", str(tiny_prepared),
            "--store", str(tmp_path / "steps")]  # fmt: skip
    from conftest import TINY_ARGS

    for name in ("a", "b"):
        monkeypatch.setattr("sys.argv", ["clpr", *args, "--out", str(tmp_path / name),
                                         *TINY_ARGS, "method.name=finetune"])  # fmt: skip
        with pytest.raises(SystemExit) as done:
            main()
        assert done.value.code in (0, None)
    assert all(o.startswith("store ") for o in _taken(tmp_path / "b").values())


def test_a_resumed_run_chains_its_next_key_on_the_key_it_logged(tiny_prepared, tmp_path):
    from clpr.engine.train import resume_protocol

    store = StepStore(tmp_path / "steps")
    cfg, protocol = tiny_config("method.name=finetune"), load_protocol(TINY_2STEP)
    run_protocol(cfg, protocol, tiny_prepared, tmp_path / "a", progress=False, store=store,
                 until_step=1)  # fmt: skip
    resume_protocol(tmp_path / "a", progress=False, store=store)
    log = RunFolder(tmp_path / "a").step_log()
    assert store.entry(log[2]["step_key"])["inputs"]["previous"] == log[1]["step_key"]
    assert store.entry(log[1]["step_key"])["inputs"]["machine"]["cpu"]  # this machine's
    _run(tiny_prepared, tmp_path / "b", "method.name=finetune", store=store)
    assert all(o.startswith("store ") for o in _taken(tmp_path / "b").values())


def test_clpr_steps_lists_what_a_store_holds(tiny_prepared, tmp_path, monkeypatch, capsys):
    from conftest import cli_refused

    from clpr.cli import main

    store = StepStore(tmp_path / "steps")
    _run(tiny_prepared, tmp_path / "a", "method.name=kdf", store=store)
    rows = store.summary()
    assert [(r["step"], r["method"]) for r in rows] == [(1, "place loss (triplet)"), (2, "kdf")]
    assert rows[0]["trained_by"] == str((tmp_path / "a").resolve()) and rows[0]["bytes"] > 0
    monkeypatch.setattr("sys.argv", ["clpr", "steps", str(tmp_path / "steps")])
    with pytest.raises(SystemExit) as done:
        main()
    assert done.value.code in (0, None)
    out = capsys.readouterr().out
    assert "2 trained steps" in out and rows[1]["key"][:12] in out
    assert "not a store" in cli_refused(monkeypatch, capsys, ["steps", tmp_path / "none"])
