"""The contrastive lineage (CCL, MICL, KDF-C): loss functions against hand computations, the
momentum key encoder, and the methods' terms on a mixed new + memory batch."""

import dataclasses
import math
from types import SimpleNamespace

import pytest
import torch
import torch.nn.functional as F

from clpr.losses.contrastive import (
    asymmetric_contrastive_loss,
    mutual_info_loss,
    sample_negatives,
    similarity_distribution_kd,
)
from clpr.losses.triplet import TripletLoss
from clpr.methods._contrastive import ContrastivePlace, partners
from clpr.methods.base import StepContext, build_method
from clpr.methods.ccl import CCL
from clpr.models.output import ModelOutput


def _unit(*shape):
    return torch.nn.functional.normalize(torch.randn(*shape, dtype=torch.float64), dim=-1)


def test_asymmetric_contrastive_loss_by_hand():
    torch.manual_seed(0)
    q, k, bank = _unit(3, 4), _unit(3, 4), _unit(5, 4)
    partner = torch.tensor([1, 0, 0])
    allowed = torch.tensor([[1, 1, 0, 0, 1], [1, 1, 1, 1, 1], [0, 0, 0, 0, 1]], dtype=torch.bool)
    tau = 0.07
    expected = 0.0
    for i in range(3):
        pos = math.exp(float(q[i] @ k[partner[i]]) / tau)
        neg = sum(math.exp(float(q[i] @ bank[m]) / tau) for m in range(5) if allowed[i, m])
        expected += -math.log(pos / (pos + neg)) / 3
    got = asymmetric_contrastive_loss(
        q, k, partner, bank, allowed, num_negatives=10, temperature=tau
    )
    assert got.item() == pytest.approx(expected, rel=1e-9)


def test_negative_sampling_draws_only_allowed_entries_and_at_most_k():
    torch.manual_seed(1)
    allowed = torch.rand(6, 50) < 0.3
    allowed[0] = False  # a query without any negative
    index, valid = sample_negatives(allowed, 8)
    assert index.shape == (6, 8) and not valid[0].any()
    for row in range(6):
        chosen = index[row][valid[row]]
        assert allowed[row, chosen].all()
        assert len(chosen) == min(8, int(allowed[row].sum())) and len(set(chosen.tolist())) == len(
            chosen
        )


def test_mutual_info_loss_matches_a_naive_loop():
    torch.manual_seed(2)
    a, t = _unit(5, 3), _unit(5, 3)
    pos = torch.zeros(5, 5, dtype=torch.bool)
    pos[0, 1] = pos[1, 0] = pos[0, 2] = pos[2, 0] = True
    neg = ~pos & ~torch.eye(5, dtype=torch.bool)
    neg[4] = False  # anchor 4 has no negative: skipped
    tau, total, count = 0.07, 0.0, 0
    for i in range(5):
        P = [j for j in range(5) if pos[i, j]]
        N = [j for j in range(5) if neg[i, j]]
        if not P or not N:
            continue
        mean_pos = sum(math.exp(float(a[i] @ t[j]) / tau) for j in P) / len(P)
        negs = sum(math.exp(float(a[i] @ t[j]) / tau) for j in N)
        total += -math.log(mean_pos / (mean_pos + negs))
        count += 1
    assert mutual_info_loss(a, t, pos, neg, tau).item() == pytest.approx(total / count, rel=1e-9)
    empty = torch.zeros(5, 5, dtype=torch.bool)
    assert mutual_info_loss(a, t, empty, neg, tau).item() == 0.0


def test_similarity_distribution_kd_by_hand_and_zero_for_equal_inputs():
    torch.manual_seed(3)
    new, old = _unit(3, 4), _unit(3, 4)
    tau, expected = 0.1, 0.0
    for i in range(3):
        others = [j for j in range(3) if j != i]
        zq = sum(math.exp(float(old[i] @ old[j]) / tau) for j in others)
        zp = sum(math.exp(float(new[i] @ new[j]) / tau) for j in others)
        for j in others:
            q = math.exp(float(old[i] @ old[j]) / tau) / zq
            p = math.exp(float(new[i] @ new[j]) / tau) / zp
            expected += q * math.log(q / p) / 3
    assert similarity_distribution_kd(new, old, tau).item() == pytest.approx(expected, rel=1e-9)
    assert similarity_distribution_kd(old, old, tau).item() == pytest.approx(0.0, abs=1e-12)


def test_partners_follow_the_pair_layout():
    pos = torch.zeros(4, 4, dtype=torch.bool)
    pos[0, 1] = pos[1, 0] = pos[2, 3] = pos[3, 2] = True
    assert partners(pos).tolist() == [1, 0, 3, 2]


class _Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.lin = torch.nn.Linear(3, 6)

    def forward(self, clouds):
        return ModelOutput(self.lin(clouds.mean(dim=1)))


class _Data:
    def __init__(self, n):
        self.non_negatives = [torch.tensor([i, i ^ 1]).numpy() for i in range(n)]

    def __len__(self):
        return len(self.non_negatives)


def _batch(n=8, memory=4):
    pos = torch.zeros(n, n, dtype=torch.bool)
    for i in range(0, n, 2):
        pos[i, i + 1] = pos[i + 1, i] = True
    neg = ~pos & ~torch.eye(n, dtype=torch.bool)
    from_memory = torch.arange(n) >= n - memory
    return SimpleNamespace(
        clouds=torch.randn(n, 16, 3),
        positives=pos,
        negatives=neg,
        ids=torch.arange(n),
        from_memory=from_memory,
    )


def _ctx(model, teacher=None, n=8):
    return StepContext(
        1,
        ("b",),
        model,
        teacher,
        torch.device("cpu"),
        0,
        4,
        place_loss=TripletLoss(),
        data=_Data(n),
        sample=torch.randn(2, 16, 3),
    )


def test_momentum_key_encoder_moves_by_one_minus_m_towards_the_query_encoder():
    torch.manual_seed(4)
    model = _Net()
    place = ContrastivePlace(CCL.Params(projection_dim=4, momentum=0.9))
    place.begin_step(_ctx(model))
    before = place.key_model.lin.weight.clone()
    with torch.no_grad():
        model.lin.weight.add_(1.0)
    place.momentum_update()
    torch.testing.assert_close(place.key_model.lin.weight, 0.9 * before + 0.1 * model.lin.weight)
    assert not place.key_model.lin.weight.requires_grad


@pytest.mark.parametrize(
    "name, params, expected",
    [
        ("ccl", {}, {"distribution"}),
        ("micl", {}, {"mi_new", "mi_seen", "mi_cp"}),
        ("micl", {"place": "contrastive"}, {"mi_new", "mi_seen", "mi_cp"}),
        ("kdf-c", {}, {"rkd", "dkd"}),
    ],
)
def test_contrastive_methods_give_their_terms_on_a_mixed_batch(name, params, expected):
    torch.manual_seed(5)
    model, teacher = _Net(), _Net().eval()
    method = build_method(name, params)
    ctx = _ctx(model, teacher)
    method.before_step(ctx)
    batch = _batch()
    out = model(batch.clouds)
    if method.place_loss is None:  # MICL-T: the engine's triplet loss
        place, stats = ctx.place_loss(out.embedding, batch.positives, batch.negatives)
    else:
        place, stats = method.place_loss(batch, out, ctx)
        out = dataclasses.replace(out, projection=stats["projection"])  # as the engine does
    terms = method.loss_terms(batch, out, ctx)
    assert set(terms) == expected and torch.isfinite(place)
    total = place + sum(terms.values())
    total.backward()
    assert model.lin.weight.grad is not None and torch.isfinite(model.lin.weight.grad).all()
    modules = method.trainable_modules()
    assert modules and any(p.grad is not None for m in modules for p in m.parameters())
    assert method.state_dict()


def test_ccl_distills_only_with_memory_in_the_batch():
    model, teacher = _Net(), _Net().eval()
    method = build_method("ccl", {})
    ctx = _ctx(model, teacher)
    method.before_step(ctx)
    batch = _batch(memory=0)
    out = model(batch.clouds)
    _, stats = method.place_loss(batch, out, ctx)
    out = dataclasses.replace(out, projection=stats["projection"])
    assert method.loss_terms(batch, out, ctx) == {}


class _BNNet(torch.nn.Module):
    """A backbone whose embeddings are far from zero mean / unit variance (as real ones)."""

    def __init__(self):
        super().__init__()
        self.lin = torch.nn.Linear(3, 6)
        self.bn = torch.nn.BatchNorm1d(6)

    def forward(self, clouds):
        return ModelOutput(5.0 + 3.0 * self.bn(self.lin(clouds.mean(dim=1))))


@pytest.mark.parametrize("mode", ["eval", "train"])
def test_micl_teacher_and_student_projections_agree_at_the_first_batch_of_step_2(mode):
    import copy

    from clpr.methods.base import freeze_as_teacher

    torch.manual_seed(0)
    model = _BNNet()
    batches = [_batch(n=16, memory=8) for _ in range(4)]
    with torch.no_grad():  # step 1 "trains" the model: BN running statistics of its data
        for b in batches * 5:
            model(b.clouds)
    teacher = freeze_as_teacher(copy.deepcopy(model), mode)
    method = build_method("micl", {})
    ctx = _ctx(model, teacher, n=16)
    ctx = dataclasses.replace(ctx, past_batches=lambda: iter(batches), teacher_mode=mode)
    method.before_step(ctx)
    assert method.head.module is not None  # created at the first continual step
    batch = batches[0]
    memory = batch.from_memory
    new = method.head.module(model(batch.clouds).embedding)[memory]  # student, train mode
    with torch.no_grad():
        old = method.teacher_projector(teacher(batch.clouds).embedding)[memory]
    cosine = F.cosine_similarity(new, old, dim=1)
    if mode == "train":  # the baselines' code: exactly the same projections
        torch.testing.assert_close(new, old, atol=1e-5, rtol=1e-5)
    else:  # running statistics of the previous model's embeddings vs the batch's own
        assert cosine.mean() > 0.9
    # what clpr did before: an untrained projector with default BN statistics in eval mode
    raw = copy.deepcopy(method.head.module)
    raw.net[1].reset_running_stats()
    with torch.no_grad():
        stale = raw.eval()(teacher(batch.clouds).embedding)[memory]
    assert F.cosine_similarity(new, stale, dim=1).mean() < cosine.mean() - 0.2


def test_a_train_mode_teacher_normalises_with_batch_statistics_and_keeps_its_running_ones():
    import copy

    from clpr.methods.base import freeze_as_teacher

    torch.manual_seed(0)
    model = _BNNet()
    teacher = freeze_as_teacher(copy.deepcopy(model), "train")
    before = teacher.bn.running_mean.clone()
    x = torch.randn(8, 16, 3) * 4 + 2
    with torch.no_grad():
        out = teacher(x).embedding
    torch.testing.assert_close(out, model.train()(x).embedding)  # batch statistics
    torch.testing.assert_close(teacher.bn.running_mean, before)  # unchanged
    assert not any(p.requires_grad for p in teacher.parameters())
    assert freeze_as_teacher(copy.deepcopy(model), "eval").training is False


def _train_step(method, model, ctx, batch, optimizer=None):
    out = model(batch.clouds)
    if method.place_loss is None:
        place, _ = ctx.place_loss(out.embedding, batch.positives, batch.negatives)
    else:
        place, stats = method.place_loss(batch, out, ctx)
        out = dataclasses.replace(out, projection=stats.get("projection"))  # as the engine
    terms = {"place": place, **method.loss_terms(batch, out, ctx)}
    if optimizer is not None:
        optimizer.zero_grad()
        sum(terms.values()).backward()
        optimizer.step()
        method.after_update(ctx)
    return {k: v.detach() for k, v in terms.items()}


@pytest.mark.parametrize(
    "name, params",
    [
        ("ewc", {}),
        ("ccl", {}),
        ("micl", {}),
        ("micl", {"place": "contrastive"}),
        ("kdf-c", {}),
    ],
)
def test_a_trained_methods_state_round_trips_to_identical_next_batch_terms(name, params):
    import copy

    torch.manual_seed(0)
    model, teacher = _Net(), _Net().eval()
    batches = [_batch() for _ in range(4)]
    ctx = dataclasses.replace(_ctx(model, teacher), past_batches=lambda: iter(batches[:2]))
    method = build_method(name, params)
    method.before_step(dataclasses.replace(ctx, teacher=_Net().eval()))  # an earlier step
    method.before_step(ctx)
    trained = list(model.parameters()) + [
        p for m in method.trainable_modules() for p in m.parameters()
    ]
    optimizer = torch.optim.SGD(trained, lr=0.5)
    for batch in batches[:3]:  # the method's state moves: bank, key encoder, projector, ...
        _train_step(method, model, ctx, batch, optimizer)
    state = copy.deepcopy(method.state_dict())

    def next_terms(m):
        torch.manual_seed(1)  # the contrastive loss draws its negatives at random
        return _train_step(m, model, ctx, batches[3])

    expected = next_terms(method)
    restored = build_method(name, params)
    restored.before_step(ctx)  # as a resumed run: before_step, then load_state_dict
    restored.load_state_dict(state)
    got = next_terms(restored)
    assert set(got) == set(expected)
    for k in expected:
        torch.testing.assert_close(got[k], expected[k], rtol=0, atol=0)
    fresh = build_method(name, params)
    fresh.before_step(ctx)
    other = next_terms(fresh)  # without the state the terms differ: the check can fail
    assert set(other) != set(expected) or any(
        not torch.equal(other[k], expected[k]) for k in expected
    )
