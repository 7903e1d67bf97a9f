"""Every registered backbone: builds from parameters, one output contract, finite forward and
backward on CPU, and a short training run on the tiny benchmark lowers the triplet loss."""

import numpy as np
import pytest
import torch

from clpr import registry
from clpr.data.artifacts import load_training_set
from clpr.errors import ClprError
from clpr.losses.triplet import TripletLoss
from clpr.models.build import build_backbone, count_parameters
from clpr.training.batches import PairBatchSampler, load_training_clouds, make_batch

BACKBONES = registry.names("backbones")
SMALL = {"pointnetvlad": {"num_points": 1024}}  # PointNetVLAD's pooling is sized to N
# (lr, mining) that trains each backbone on 36 tiny clouds in 3 epochs. PointNetVLAD's 19.8 M
# parameters diverge at lr 1e-3 here (its authors used 5e-6 .. 1e-4); the paper's 1e-4 works.
RECIPE = {"pointnetvlad": (1e-4, "hard")}
# Points per cloud in the short training: 1024, TransLoc3D 512 (its attention makes 3 epochs at
# 1024 points take 37 s on one AVX2 core; at 512 the loss still falls to 3 % of its start).
STRIDE = {"transloc3d": 8}


def _model(name, **extra):
    torch.manual_seed(0)
    return build_backbone(name, **SMALL.get(name, {}), **extra)


def test_all_paper_backbones_are_registered():
    assert {"pointnetvlad", "minkloc3d", "logg3d", "transloc3d"} <= set(BACKBONES)


@pytest.mark.parametrize("name", BACKBONES)
def test_forward_backward_contract(name):
    model = (
        _model(name, output_dim=64)
        if name != "minkloc3d" and "mink" not in name
        else _model(name, feature_size=64)
    )
    clouds = torch.rand(3, 1024, 3) * 2 - 1
    out = model(clouds)
    assert out.embedding.shape == (3, 64)  # D follows the parameters, it is not fixed at 256
    assert torch.isfinite(out.embedding).all()
    out.embedding.square().sum().backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0
    model.eval()
    with torch.no_grad():
        a, b = model(clouds).embedding, model(clouds).embedding
    torch.testing.assert_close(a, b)


def test_unknown_backbone_and_parameter_errors():
    with pytest.raises(ClprError, match="unknown backbone 'pointnet'; valid: .*pointnetvlad"):
        build_backbone("pointnet")
    with pytest.raises(ClprError, match="unknown parameter\\(s\\) widht; valid:"):
        build_backbone("minkloc3d", widht=3)


def test_parameter_counts_match_the_originals():
    # PointNetVLAD 19.78 M and MinkLoc3D 1.06 M as published; see docs/benchmarks.md.
    assert abs(count_parameters(build_backbone("pointnetvlad")) - 19.78e6) < 0.02e6
    assert abs(count_parameters(build_backbone("minkloc3d")) - 1.06e6) < 0.01e6


def _hard_triplet_loss(model, batches):
    """Batch-hard triplet loss averaged over every valid anchor (not only the non-zero ones), so
    that it can only fall when the embedding really separates places."""
    values = []
    with torch.no_grad():
        for b in batches:
            e = model(b.clouds).embedding
            d = torch.cdist(e, e)
            hardest_pos = torch.where(b.positives, d, -1.0).max(1).values
            hardest_neg = torch.where(b.negatives, d, float("inf")).min(1).values
            valid = b.positives.any(1) & b.negatives.any(1)
            values.append(torch.relu(hardest_pos - hardest_neg + 0.2)[valid].mean().item())
    return float(np.mean(values))


@pytest.mark.parametrize("name", BACKBONES)
def test_short_training_lowers_triplet_loss(name, tiny_prepared, tiny_root):
    ts = load_training_set(tiny_prepared / "urban.train.npz", tiny_root)
    clouds = load_training_clouds(ts, tiny_root)[:, :: STRIDE.get(name, 4)].copy()
    sampler = PairBatchSampler(ts, 12, np.random.default_rng(0))
    model = _model(name)
    lr, mining = RECIPE.get(name, (1e-3, "all"))
    loss_fn = TripletLoss(mining=mining)
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    probe = [make_batch(ts, clouds, ids) for ids in sampler.epoch()]
    before = _hard_triplet_loss(model, probe)
    for _ in range(3):
        for ids in sampler.epoch():
            batch = make_batch(ts, clouds, ids)
            loss, _ = loss_fn(model(batch.clouds).embedding, batch.positives, batch.negatives)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    after = _hard_triplet_loss(model, probe)
    assert after < 0.7 * before, (before, after)
