"""The engine end to end on the tiny benchmark (fine-tuning, MinkLoc3D, one epoch per step)."""

import json

import numpy as np
import pytest
import torch
from conftest import TINY_2STEP, tiny_config

from clpr.config import load_config
from clpr.data.artifacts import load_training_set
from clpr.engine.train import run_protocol
from clpr.methods.base import build_method
from clpr.protocol import load_protocol
from clpr.training.memory import ReplayMemory
from clpr.training.mixing import mix


def test_finetune_runs_the_4step_protocol_and_writes_a_self_describing_run(tiny_prepared, tmp_path):
    cfg = load_config(
        None,
        [
            "optim.epochs=1",
            "batch.initial=8",
            "memory.pairs=16",
            "eval.batch=64",
            "method.params.replay=true",
            "backbone.params.voxel_size=0.03",
        ],
    )
    run = tmp_path / "run"
    matrix = run_protocol(cfg, load_protocol("synth-4step"), tiny_prepared, run, progress=False)
    assert matrix.shape == (4, 5)
    # lower triangle filled, unseen only at the end
    assert np.isnan(matrix[0, 1:]).all() and np.isfinite(matrix[3]).all()
    assert np.isfinite(np.diag(matrix[:, :4])).all() and np.isnan(matrix[:3, 4]).all()
    assert ((matrix[np.isfinite(matrix)] >= 0) & (matrix[np.isfinite(matrix)] <= 100)).all()
    for name in (
        "config.yaml",
        "protocol.yaml",
        "versions.json",
        "recall_matrix.json",
        "recall_matrix.csv",
        "metrics.json",
        "scalars.csv",
    ):
        assert (run / name).is_file(), name
    metrics = json.loads((run / "metrics.json").read_text())
    assert set(metrics) >= {"mean_recall_at_1", "forgetting", "forgetting_legacy"}
    ckpt = torch.load(run / "checkpoints" / "step_4.pt", weights_only=False)
    assert ckpt["backbone"]["name"] == "minkloc3d" and ckpt["teacher"] is not None
    assert {e for e, _, _ in ckpt["memory"]["pairs"]} == {"urban", "campus", "riverside", "suburb"}
    assert len((run / "scalars.csv").read_text().splitlines()) == 1 + 4
    assert list((run / "tensorboard" / "train").glob("events.out.tfevents.*"))
    assert list((run / "tensorboard" / "recall").glob("events.out.tfevents.*"))


def test_memory_items_are_positive_only_to_their_partner(tiny_prepared, tiny_root):
    urban = load_training_set(tiny_prepared / "urban.train.npz", tiny_root)
    campus = load_training_set(tiny_prepared / "campus.train.npz", tiny_root)
    memory = ReplayMemory(4)
    memory.update("urban", urban, np.random.default_rng(0))
    clouds_u = np.zeros((len(urban), 2, 3), np.float32)
    clouds_c = np.ones((len(campus), 2, 3), np.float32)
    stored = [(p, urban, clouds_u[p.anchor], clouds_u[p.positive]) for p in memory.pairs]
    data, clouds, envs = mix([(campus, clouds_c)], stored)
    n = len(campus)
    assert len(data) == n + 8 and (envs[n:] == "urban").all() and clouds.shape[0] == n + 8
    for k in range(4):
        a, p = n + 2 * k, n + 2 * k + 1
        assert data.positives[a].tolist() == [p] and data.positives[p].tolist() == [a]
        assert not np.isin(data.non_negatives[a], np.arange(n)).any()  # campus: all negatives


def _two_step(tiny_prepared, run, *extra):
    cfg = tiny_config(*extra)
    return run_protocol(cfg, load_protocol(TINY_2STEP), tiny_prepared, run, progress=False)


def _final(run):
    return torch.load(run / "checkpoints" / "step_2.pt", weights_only=False)


def test_a_run_started_from_another_runs_step_1_ends_bit_identical(
    trained_run, tiny_prepared, tmp_path
):
    full = trained_run("method.name=kdf")  # trained its own step 1
    run = tmp_path / "shared"
    shared = _two_step(tiny_prepared, run, "method.name=kdf", f"initial_from={full}")
    # RNG, memory and weights restored exactly
    np.testing.assert_array_equal(np.array(_final(full)["recall"], dtype=float), shared)
    mine = _final(tmp_path / "shared")
    for key, value in _final(full)["model"].items():
        assert torch.equal(mine["model"][key], value), key
    assert mine["global_epoch"] == _final(full)["global_epoch"] == 2  # step 1's epoch counts
    scalars = (tmp_path / "shared" / "scalars.csv").read_text().splitlines()
    assert all(not line.startswith("1,") for line in scalars[1:])  # step 1 was not retrained


def test_initial_from_refuses_a_different_step_1(tiny_prepared, tmp_path):
    import pytest

    from clpr.errors import ClprError

    source = tmp_path / "src"
    _two_step(tiny_prepared, source)
    with pytest.raises(ClprError, match="different 'seed'"):
        _two_step(tiny_prepared, tmp_path / "a", "seed=1", f"initial_from={source}")
    with pytest.raises(ClprError, match="contrastive loss"):
        _two_step(tiny_prepared, tmp_path / "b", "method.name=ccl", f"initial_from={source}")
    with pytest.raises(ClprError, match="step_1.pt not found"):
        _two_step(tiny_prepared, tmp_path / "c", f"initial_from={tmp_path / 'nothing'}")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    # a step 1 made before a config key existed compares as that key's default
    import yaml

    from clpr.engine.initial import load_initial

    raw = yaml.safe_load((source / "config.yaml").read_text())
    del raw["batch"]["split"]
    (source / "config.yaml").write_text(yaml.safe_dump(raw))
    cfg = tiny_config(f"initial_from={source}")
    assert load_initial(cfg, "triplet").next_step == 1
    chunked = tiny_config("batch.split=2", f"initial_from={source}")
    with pytest.raises(ClprError, match="different 'batch'"):
        load_initial(chunked, "triplet")


def test_teacher_is_frozen_in_eval_mode_and_finetune_replays_nothing(
    trained_run, tiny_prepared, tmp_path, monkeypatch
):
    from clpr.methods.finetune import FineTune

    seen = []

    def spy(self, batch, out, ctx):
        if ctx.teacher is not None:
            before = {k: v.clone() for k, v in ctx.teacher.state_dict().items()}
            ctx.teacher(batch.clouds)  # a teacher forward must not touch BN statistics
            unchanged = all(torch.equal(before[k], v) for k, v in ctx.teacher.state_dict().items())
            grads = any(p.requires_grad for p in ctx.teacher.parameters())
            seen.append((ctx.teacher.training, unchanged, grads, bool(batch.from_memory.any())))
        return {}

    monkeypatch.setattr(FineTune, "loss_terms", spy)
    first = trained_run("method.name=finetune")  # the teacher exists from step 2 on
    _two_step(tiny_prepared, tmp_path / "run", f"initial_from={first}")
    assert seen and all(s == (False, True, False, False) for s in seen)


@pytest.mark.parametrize(
    "method, params, replayed",
    [
        ("lwf", "{}", False),
        ("ewc", "{}", False),
        ("lwf", "{replay: true}", True),
        ("incloud", "{}", True),
    ],
)
def test_lwf_and_ewc_are_rehearsal_free_by_default(
    method, params, replayed, trained_run, tiny_prepared, tmp_path, monkeypatch
):
    from clpr.methods.base import Method

    cls = type(build_method(method, {}))
    original = cls.loss_terms
    seen = []

    def spy(self, batch, out, ctx):
        if ctx.teacher is not None:
            seen.append(bool(batch.from_memory.any()))
        return original(self, batch, out, ctx)

    monkeypatch.setattr(cls, "loss_terms", spy)
    assert issubclass(cls, Method)
    first = trained_run("method.name=finetune")  # batches carry memory from step 2 on
    _two_step(tiny_prepared, tmp_path / "run", f"method.name={method}", f"method.params={params}",
              f"initial_from={first}")  # fmt: skip
    assert seen and (any(seen) if replayed else not any(seen))


def test_a_train_mode_teacher_is_evaluated_with_its_running_statistics(
    trained_run, tiny_prepared, tmp_path
):
    source = trained_run("method.name=kdf")
    eval_mode = np.array(_final(source)["recall"], dtype=float)
    train_mode = _two_step(
        tiny_prepared, tmp_path / "t", "method.name=kdf", "teacher.mode=train",
        f"initial_from={source}",
    )  # fmt: skip
    np.testing.assert_array_equal(eval_mode[0], train_mode[0])  # the same step 1
    assert np.isfinite(train_mode[-1]).all()
    step2 = torch.load(tmp_path / "t" / "checkpoints" / "step_2.pt", weights_only=False)
    step1 = torch.load(source / "checkpoints" / "step_1.pt", weights_only=False)
    for key, value in step2["teacher"].items():  # the fused teacher half is step 1's model
        if "num_batches_tracked" not in key:
            assert torch.equal(value, step1["model"][key]), key
