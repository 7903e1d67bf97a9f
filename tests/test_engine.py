"""The engine end to end on the tiny benchmark (fine-tuning, MinkLoc3D, one epoch per step)."""

import json

import numpy as np
import torch

from clpr.config import load_config
from clpr.data.artifacts import load_training_set
from clpr.data.mixing import mix
from clpr.engine.train import run_protocol
from clpr.memory import ReplayMemory
from clpr.protocol import load_protocol


def test_finetune_runs_the_4step_protocol_and_writes_a_self_describing_run(tiny_prepared, tmp_path):
    cfg = load_config(
        None, ["optim.epochs=1", "batch.initial=8", "memory.pairs=16", "eval.batch=64"]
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
    assert list((run / "tensorboard").glob("events.out.tfevents.*"))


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
