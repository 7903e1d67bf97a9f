"""Learning curves (eval.curve_every): points where asked, the step's end equal to the recall
matrix, a run with curves trains exactly as one without, a resumed run keeps only the points of
the epochs its checkpoint includes."""

import numpy as np
import torch
from conftest import TINY_2STEP, tiny_config

from clpr.engine import curve
from clpr.engine.train import run_protocol
from clpr.protocol import load_protocol
from clpr.run import RunFolder

# Two epochs per step with a learning-rate drop after the first: curve points inside a step and
# at its end, on both sides of the drop.
ARGS = ["method.name=kdf", "optim.epochs=2", "optim.milestones=[1]"]


def test_curves_are_recorded_without_changing_the_training(trained_run, tiny_prepared, tmp_path):
    plain = trained_run(*ARGS)
    cfg = tiny_config(*ARGS, "eval.curve_every=1")
    protocol = load_protocol(TINY_2STEP)
    curved = run_protocol(cfg, protocol, tiny_prepared, tmp_path / "curved", progress=False)
    for name in ("step_1.pt", "step_2.pt"):
        a = torch.load(plain / "checkpoints" / name, weights_only=False)
        b = torch.load(tmp_path / "curved" / "checkpoints" / name, weights_only=False)
        assert all(torch.equal(a["model"][k], b["model"][k]) for k in a["model"])
        np.testing.assert_array_equal(np.array(a["recall"]), np.array(b["recall"]))
    assert not (plain / RunFolder.CURVE).exists()
    from clpr.sweep.cells import is_run_folder

    assert is_run_folder(tmp_path / "curved")  # a sweep continues such a cell

    rows = RunFolder(tmp_path / "curved").curve()
    points = [(r["step"], r["epoch"], r["global_epoch"], r["environment"]) for r in rows]
    assert points == [
        (1, 1, 1, "urban"),
        (1, 2, 2, "urban"),  # the step's end
        (2, 1, 3, "urban"),
        (2, 1, 3, "campus"),
        (2, 2, 4, "urban"),
        (2, 2, 4, "campus"),  # unseen is never trained: not on the curve
    ]
    ends = {(r["step"], r["environment"]): r["recall_at_1"] for r in rows if r["epoch"] == 2}
    names = load_protocol(TINY_2STEP).evaluated_environments()
    assert ends[(1, "urban")] == round(curved[0, names.index("urban")], 4)
    assert ends[(2, "campus")] == round(curved[1, names.index("campus")], 4)
    assert all(0.0 <= r["recall_at_1"] <= 100.0 for r in rows)
    # so curves are not part of what defines a run: both runs are one experiment to the ledger
    from clpr.results.collect import definition_of

    def defined(folder):
        run = RunFolder(folder)
        return definition_of(run.config_data(), run.protocol_data(), tiny_prepared)

    assert defined(plain)["sha256"] == defined(tmp_path / "curved")["sha256"]


def test_seen_and_current_environments_of_a_step():
    protocol = load_protocol("synth-4step")
    assert curve.curve_environments(protocol, 0, "seen") == ["urban"]
    # step 3 evaluates every environment; the curve follows the trained ones only
    assert curve.curve_environments(protocol, 2, "seen") == ["urban", "campus", "riverside"]
    assert curve.curve_environments(protocol, 2, "current") == ["riverside"]


def test_due_skips_the_last_epoch_and_off():
    assert [e for e in range(6) if curve.due(2, e, 6)] == [1, 3]
    assert not any(curve.due(0, e, 6) for e in range(6))
    assert [e for e in range(3) if curve.due(1, e, 3)] == [0, 1]


def test_a_resumed_log_keeps_only_the_checkpointed_epochs(tmp_path):
    folder = RunFolder(tmp_path)
    log = folder.curve_log()
    log.write(1, 1, 1, {"urban": 10.0})
    log.write(1, 2, 2, {"urban": 20.0})
    log.write(2, 1, 3, {"urban": 15.0, "campus": 30.0})
    # a checkpoint after epoch 2 of step 1: the step-2 point is trained again, so it goes
    folder.curve_log(keep=lambda s, e: s < 1 or (s == 1 and e <= 2))
    assert [(r["step"], r["epoch"]) for r in folder.curve()] == [(1, 1), (1, 2)]
    folder.curve_log()  # a fresh run (no checkpoint) in the same folder starts over
    assert folder.curve() == []
