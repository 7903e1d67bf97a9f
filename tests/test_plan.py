"""``clpr train --plan``: per step the training scans, the replayed memory and its shares, the
final batch and its share, the updates and the minutes, before anything trains; and the
``regime`` preset's sizes against the paper's ratios (from its plan, no scan simulated)."""

import json
import math

import pytest
from conftest import TINY_2STEP
from test_cli import clpr

from clpr.config import load_config
from clpr.engine import plan as planner
from clpr.protocol import load_protocol


def _plan(tmp_path, prepared, *overrides):
    res = clpr("train", "--protocol", TINY_2STEP, "--prepared", prepared, "--plan", "--json",
               "batch.initial=8", "batch.max=16", "memory.pairs=8", "optim.epochs=3",
               "optim.initial_epochs=2", "eval.curve_every=1", *overrides,
               cwd=tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def test_the_plan_gives_each_steps_data_shares_updates_and_minutes(tmp_path, tiny_prepared):
    index = json.loads((tiny_prepared / "prepared.json").read_text())["environments"]
    urban, campus = index["urban"]["train_scans"], index["campus"]["train_scans"]
    kdf = _plan(tmp_path, tiny_prepared, "method.name=kdf")
    first, second = kdf["steps"]
    assert (first["train_scans"], first["memory_clouds"], first["epochs"]) == (urban, 0, 2)
    assert (second["train_scans"], second["memory_clouds"]) == (campus, 16)  # 8 pairs
    assert second["memory_of_step"] == pytest.approx(16 / (campus + 16), abs=1e-4)
    assert second["memory_of_old"] == pytest.approx(16 / urban, abs=1e-4)
    assert second["final_batch"] == 16
    assert second["final_batch_of_step"] == pytest.approx(16 / campus, abs=1e-4)
    items = campus + 16  # batches of 8 throughout, or 8 then 11 then 15 (expansion 1.4)
    assert second["updates_most"] == 3 * math.ceil(items / 8)
    assert second["updates_fewest"] == sum(math.ceil(items / b) for b in (8, 11, 15))
    assert second["curve_points"] == 2  # after epochs 1 and 2; the step's end is the third
    assert 0 < second["minutes"] < second["minutes_with_teacher"]
    assert kdf["train_s_per_cloud"] > kdf["eval_s_per_cloud"] > 0
    # the tiny benchmark is far from the paper's regime, and the plan says how
    assert any("final batch" in p for p in second["outside_regime"])
    assert any("of an old environment" in p for p in second["outside_regime"])
    plain = _plan(tmp_path, tiny_prepared, "method.name=finetune")
    assert plain["steps"][1]["memory_clouds"] == 0  # fine-tuning replays nothing
    assert list(tmp_path.iterdir()) == []  # a plan writes nothing
    table = clpr("train", "--protocol", TINY_2STEP, "--prepared", tiny_prepared, "--plan",
                 "method.name=kdf", cwd=tmp_path)  # fmt: skip
    assert table.returncode == 0 and "memory" in table.stdout and "ms per training cloud" in (
        table.stdout)  # fmt: skip


def test_plan_options_that_make_no_sense_are_one_line_errors(tmp_path):
    for args in (("--json",), ("--plan", "--resume", tmp_path)):
        res = clpr("train", *args, cwd=tmp_path)
        assert res.returncode == 2 and "--plan plans a new run" in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1


def test_the_regime_config_is_within_the_papers_ratios_on_the_regime_preset():
    """configs/regime.yaml on the preset's sizes (its environments' training scans and distinct
    queries as its plan makes them): every step inside the limits."""
    from pathlib import Path

    from clpr.synth.environments import ENVIRONMENTS
    from clpr.synth.generate import build_environment
    from clpr.synth.plan import TEST, TRAIN
    from clpr.synth.presets import get_preset

    preset, sizes = get_preset("regime"), {}
    for name, spec in ENVIRONMENTS.items():
        _, jobs, _ = build_environment(spec, preset, 0)
        train = sum(j.split == TRAIN for j in jobs)
        test = [j for j in jobs if j.split == TEST]
        if spec.eval_style == "multi_session":
            queries = len(test)  # every test scan of a run is a query of the others
        else:  # a revisit: a scan of the second lap over the test stretches
            queries = sum(j.s >= preset.route_m[name] for j in test)
        sizes[name] = planner.EnvironmentSizes(train, len(test), queries)
    repo = Path(__file__).resolve().parents[1]
    cfg = load_config(repo / "configs" / "regime.yaml", [])
    steps = planner.plan_protocol(load_protocol("synth-4step"), cfg, sizes, replays=True)
    assert [s.problems() for s in steps] == [[], [], [], []]
    assert min(s.fewest_queries for s in steps) >= 300
    assert all(s.memory_clouds == 64 for s in steps[1:])
    small = planner.plan_protocol(load_protocol("synth-4step"),
                                  load_config(repo / "configs" / "synth-small-minkloc3d.yaml", []),
                                  {**sizes, **{n: planner.EnvironmentSizes(380, 300, 300)
                                               for n in ("urban", "campus", "riverside",
                                                         "suburb")}}, replays=True)  # fmt: skip
    assert any("memory" in p for p in small[1].problems())  # small's 128 clouds of ~380
