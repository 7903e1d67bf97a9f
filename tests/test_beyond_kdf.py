"""Rehearsal enhancement (kdf-plus) and fusion at a constant descriptor size (kdf-compact)."""

import math

import numpy as np
import pytest
import torch
from conftest import TINY_2STEP, tiny_config

from clpr.engine import loop as engine
from clpr.engine.train import resume_protocol, run_protocol
from clpr.losses.fusion import fused_target, relational_distance_loss
from clpr.losses.rehearsal import rehearsal_loss
from clpr.methods.base import build_method
from clpr.protocol import load_protocol


def test_rehearsal_asks_each_replayed_pair_to_beat_its_old_loss_by_a_share():
    # 1-D embeddings; items 0, 1 replayed (0's positive is 1), 2 and 3 new and negatives of 0/1
    positives = torch.tensor([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]).bool()
    negatives = torch.tensor([[0, 0, 1, 1], [0, 0, 1, 1], [1, 1, 0, 0], [1, 1, 0, 0]]).bool()
    replayed = torch.tensor([True, True, False, False])
    old = torch.tensor([[0.0], [0.5], [0.6], [3.0]])
    # teacher: anchor 0: d(0,1) = 0.5, nearest negative 2 at 0.6 -> 0.5 - 0.6 + 0.2 = 0.1
    #          anchor 1: d(1,0) = 0.5, nearest negative 2 at 0.1 -> 0.5 - 0.1 + 0.2 = 0.6
    new = torch.tensor([[0.0], [0.5], [0.6], [3.0]], requires_grad=True)
    loss = rehearsal_loss(new, old, positives, negatives, replayed, 0.2, decrease=0.1)
    # student == teacher: [l - 0.9 l]_+ = 0.1 l per anchor: mean(0.01, 0.06)
    assert float(loss.detach()) == pytest.approx(0.035)
    loss.backward()
    assert new.grad.abs().sum() > 0
    better = torch.tensor([[0.0], [0.3], [1.5], [3.0]])  # positives closer, negatives farther
    assert (
        float(rehearsal_loss(better, old, positives, negatives, replayed, 0.2, decrease=0.1)) == 0.0
    )
    nothing = torch.zeros(4, dtype=torch.bool)  # no replayed anchor in the batch
    assert (
        float(rehearsal_loss(new, old, positives, negatives, nothing, 0.2, decrease=0.1).detach())
        == 0.0
    )


def test_the_fused_target_ranks_like_the_fused_descriptor_at_one_models_scale():
    g = torch.Generator().manual_seed(0)
    old, new = torch.randn(6, 4, generator=g), torch.randn(6, 4, generator=g)
    target = fused_target(old, new)
    d2 = torch.cdist(old, old) ** 2 + torch.cdist(new, new) ** 2
    assert torch.allclose(torch.cdist(target, target) ** 2, d2 / 2, atol=1e-5)
    assert float(relational_distance_loss(target * 3.0, target)) == pytest.approx(0.0, abs=1e-6)
    assert float(relational_distance_loss(old, target)) > 1e-3


def _run(prepared, out, *extra):
    cfg = tiny_config(*extra)
    return run_protocol(cfg, load_protocol(TINY_2STEP), prepared, out, progress=False)


def _terms(run):
    import csv
    import json

    with open(run / "scalars.csv", newline="") as f:
        return [
            (int(r["step"]), int(r["epoch"]), json.loads(r["terms"])) for r in csv.DictReader(f)
        ]


def test_kdf_compact_consolidates_describes_at_one_width_and_resumes_exactly(
    trained_run, tiny_prepared, tmp_path, monkeypatch
):
    # step 2 only, from the session's triplet step 1 (the same as one trained in place)
    first = f"initial_from={trained_run('method.name=finetune')}"
    extra = ["method.name=kdf-compact", "method.params.consolidation=2", first]
    full_run = trained_run(*extra)
    full = np.array(torch.load(full_run / "checkpoints" / "step_2.pt")["recall"], dtype=float)
    rows = _terms(full_run)
    step2 = [(e, t) for s, e, t in rows if s == 2]
    assert [e for e, _ in step2] == [1, 2, 3]  # the step's own epoch, then 2 consolidating
    assert all("rkd" in t and "fusion_rank" not in t for e, t in step2 if e == 1)
    assert all(t["fusion_rank"] > 0 and t["fusion_distance"] > 0 for e, t in step2 if e > 1)
    method = build_method("kdf-compact", {})
    model = torch.nn.Linear(3, 5)

    class Backbone(torch.nn.Module):
        def forward(self, x):
            from clpr.models.output import ModelOutput

            return ModelOutput(model(x))

    assert method.describe(Backbone(), Backbone(), torch.zeros(2, 3)).shape == (2, 5)
    # killed inside the consolidation (after its first epoch's checkpoint), then resumed
    original = engine.ContinualRun._epoch

    def crash(self, step, epoch):
        if step.t == 1 and epoch == 2:  # after the first consolidation epoch's checkpoint
            raise KeyboardInterrupt
        return original(self, step, epoch)

    monkeypatch.setattr(engine.ContinualRun, "_epoch", crash)
    with pytest.raises(KeyboardInterrupt):
        _run(tiny_prepared, tmp_path / "killed", *extra)
    monkeypatch.setattr(engine.ContinualRun, "_epoch", original)
    resumed = resume_protocol(tmp_path / "killed", progress=False)
    np.testing.assert_array_equal(full, resumed)


def test_kdf_plus_logs_its_rehearsal_term_beside_kdfs(trained_run, tiny_prepared, tmp_path):
    first = f"initial_from={trained_run('method.name=finetune')}"  # a random-policy step 1
    _run(tiny_prepared, tmp_path / "plus", "method.name=kdf-plus", "memory.policy=loss_aware",
         first)  # fmt: skip
    step2 = [t for s, _, t in _terms(tmp_path / "plus") if s == 2]
    assert all({"place", "rkd", "dkd", "rehearsal"} <= set(t) for t in step2)
    assert any(t["rehearsal"] > 0 for t in step2) and all(
        math.isfinite(t["rehearsal"]) for t in step2
    )
