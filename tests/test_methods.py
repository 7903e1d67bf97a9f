"""Loss terms of every method against hand computations / naive loops, and a registry-wide
contract: every registered method runs a 2-step protocol on the tiny benchmark."""

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from conftest import TINY_2STEP, TINY_JOINT

from clpr import registry
from clpr.config import load_config
from clpr.engine.train import run_protocol
from clpr.errors import ClprError
from clpr.methods.base import StepContext, build_method, relaxation
from clpr.methods.incloud import angles, structure_aware_loss
from clpr.methods.kdf import distribution_kd_loss, ranking_kd_loss, soft_ranks
from clpr.methods.lwf import lwf_loss
from clpr.models.output import ModelOutput
from clpr.protocol import load_protocol


def test_relaxation_matches_incloud_values():
    values = [relaxation(e - 1, 60) for e in (1, 15, 30, 31, 45, 60)]
    np.testing.assert_allclose(values, [0.9933, 0.933, 0.521, 0.479, 0.079, 0.0067], atol=6e-4)


def test_lwf_is_kl_over_embedding_dimensions():
    new, old = torch.tensor([[1.0, 2.0, 0.0]]), torch.tensor([[0.0, 2.0, 2.0]])
    q = torch.softmax(old / 2, 1)
    p = torch.softmax(new / 2, 1)
    expected = float((q * (q.log() - p.log())).sum())
    assert lwf_loss(new, old, 2.0).item() == pytest.approx(expected)
    assert lwf_loss(old, old, 2.0).item() == pytest.approx(0.0, abs=1e-7)


def test_angles_match_a_naive_loop():
    e = torch.randn(5, 3, dtype=torch.float64)
    a = angles(e)
    for i, j, k in itertools.product(range(5), repeat=3):
        u = F.normalize(e[j] - e[i], dim=0) if i != j else torch.zeros(3, dtype=e.dtype)
        v = F.normalize(e[k] - e[i], dim=0) if i != k else torch.zeros(3, dtype=e.dtype)
        assert a[i, j, k].item() == pytest.approx(float(u @ v), abs=1e-12)


def test_structure_loss_is_zero_for_a_rotated_scaled_copy_and_positive_otherwise():
    e = torch.randn(6, 4, dtype=torch.float64)
    q, _ = torch.linalg.qr(torch.randn(4, 4, dtype=torch.float64))
    assert structure_aware_loss(3 * e @ q + 1, e).item() == pytest.approx(0.0, abs=1e-12)
    assert structure_aware_loss(torch.randn(6, 4, dtype=torch.float64), e).item() > 0


def _naive_ranks(emb, tau):
    n = len(emb)
    s = -torch.cdist(emb, emb)
    r = torch.ones(n, n, dtype=emb.dtype)
    for q in range(n):
        for i in range(n):
            if i == q:
                continue
            total = 1.0
            for j in range(n):
                if j not in (i, q):
                    total = total + torch.sigmoid((s[q, j] - s[q, i]) / tau)
            r[q, i] = total
    return r


def test_soft_ranks_and_ranking_kd_match_naive_loops_with_gradients():
    torch.manual_seed(0)
    new = torch.randn(7, 3, dtype=torch.float64, requires_grad=True)
    old = torch.randn(7, 3, dtype=torch.float64)
    torch.testing.assert_close(soft_ranks(new, 0.3, chunk=3), _naive_ranks(new, 0.3))
    loss = ranking_kd_loss(new, old, 0.3)
    naive = (_naive_ranks(new, 0.3) - _naive_ranks(old, 0.3)).abs().sum() / 7**3
    assert loss.item() == pytest.approx(naive.item())
    (g1,) = torch.autograd.grad(loss, new)
    (g2,) = torch.autograd.grad(naive, new)
    torch.testing.assert_close(g1, g2)


def test_soft_ranks_approach_hard_ranks_at_low_temperature():
    emb = torch.tensor([[0.0], [1.0], [3.0], [7.0]])
    r = soft_ranks(emb, 1e-3)
    # from query 0: point 1 is nearest (rank 1), then 2 (rank 2), then 3 (rank 3)
    assert r[0, 1:].round().tolist() == [1.0, 2.0, 3.0]


def test_distribution_kd_divergences():
    a, b = torch.tensor([[1.0, 0.0, -1.0]]), torch.tensor([[0.0, 0.5, 0.0]])
    kl_ab = lwf_loss(a, b, 2.0).item()  # KL(softmax(b/2) || softmax(a/2))
    assert distribution_kd_loss(a, b, 2.0, "kl").item() == pytest.approx(kl_ab)
    skl = distribution_kd_loss(a, b, 2.0, "skl").item()
    assert skl == pytest.approx(distribution_kd_loss(b, a, 2.0, "skl").item())
    assert skl == pytest.approx(kl_ab + lwf_loss(b, a, 2.0).item())
    js = distribution_kd_loss(a, b, 2.0, "js").item()
    assert 0 < js < math.log(2)
    assert distribution_kd_loss(a, a, 2.0, "skl").item() == pytest.approx(0.0, abs=1e-7)


class _Teacher(torch.nn.Module):
    def forward(self, clouds):
        return ModelOutput(clouds.mean(dim=1) * 2)


def _ctx(teacher=None, epoch=0):
    return StepContext(1, ("b",), None, teacher, torch.device("cpu"), epoch, 10)


@pytest.mark.parametrize("name", ["lwf", "incloud", "kdf"])
def test_distillation_methods_need_a_teacher_and_return_named_finite_terms(name):
    method = build_method(name, {})
    batch = SimpleNamespace(clouds=torch.randn(6, 32, 3))
    out = ModelOutput(torch.randn(6, 3, requires_grad=True))
    assert method.loss_terms(batch, out, _ctx()) == {}
    terms = method.loss_terms(batch, out, _ctx(_Teacher()))
    assert terms and all(torch.isfinite(v) and v.requires_grad for v in terms.values())


def test_kdf_fusion_concatenates_old_and_new_and_switches_off():
    clouds = torch.randn(4, 16, 3)
    model = _Teacher()
    kdf = build_method("kdf", {})
    assert kdf.describe(model, None, clouds).shape == (4, 3)
    assert kdf.describe(model, _Teacher(), clouds).shape == (4, 6)  # D doubles
    assert build_method("kdf", {"fusion": False}).describe(model, _Teacher(), clouds).shape == (
        4,
        3,
    )
    only_rkd = build_method("kdf", {"dkd": False})
    out = ModelOutput(torch.randn(4, 3, requires_grad=True))
    assert set(only_rkd.loss_terms(SimpleNamespace(clouds=clouds), out, _ctx(_Teacher()))) == {
        "rkd"
    }


def test_unknown_method_and_parameter():
    with pytest.raises(ClprError, match="unknown method 'kdff'; valid: .*kdf"):
        build_method("kdff", {})
    with pytest.raises(ClprError, match="unknown parameter\\(s\\) lamda"):
        build_method("kdf", {"lamda": 1})
    with pytest.raises(ClprError, match="divergence must be skl, kl or js"):
        build_method("kdf", {"divergence": "hellinger"})


@pytest.mark.parametrize("name", registry.names("methods"))
def test_every_method_runs_a_two_step_protocol(name, tiny_prepared, tmp_path):
    cfg = load_config(
        None,
        [
            "optim.epochs=1",
            "batch.initial=8",
            "memory.pairs=8",
            f"method.name={name}",
            "eval.batch=64",
        ],
    )
    protocol = TINY_JOINT if name == "joint" else TINY_2STEP  # joint is one step by design
    matrix = run_protocol(
        cfg, load_protocol(protocol), tiny_prepared, tmp_path / name, progress=False
    )
    assert np.isfinite(matrix[-1]).all()
    log = (tmp_path / name / "scalars.csv").read_text()
    assert "nan" not in log.lower()
    method = build_method(name, {})
    method.load_state_dict(method.state_dict())


def test_ewc_penalty_by_hand_and_fisher_on_the_given_past_batches():
    from clpr.methods.ewc import diagonal_fisher, ewc_penalty

    model = torch.nn.Linear(2, 1, bias=False)
    with torch.no_grad():
        model.weight[:] = torch.tensor([[1.0, 2.0]])
    anchor = {"weight": torch.tensor([[0.0, 0.0]])}
    fisher = {"weight": torch.tensor([[3.0, 0.5]])}
    assert ewc_penalty(model, anchor, fisher).item() == pytest.approx(3 * 1 + 0.5 * 4)

    class Wrap(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.lin = torch.nn.Linear(1, 1, bias=False)

        def forward(self, clouds):
            return ModelOutput(self.lin(clouds[:, 0, :1]))

    net = Wrap()
    with torch.no_grad():
        net.lin.weight.fill_(2.0)

    def loss(emb, pos, neg):  # L = sum(emb) -> dL/dw = sum(x)
        return emb.sum(), {}

    past = [
        SimpleNamespace(clouds=torch.tensor([[[1.0]], [[2.0]]]), positives=None, negatives=None),
        SimpleNamespace(clouds=torch.tensor([[[0.5]]]), positives=None, negatives=None),
    ]
    f = diagonal_fisher(net, past, loss)
    assert f["lin.weight"].item() == pytest.approx((3.0**2 + 0.5**2) / 2)
    assert net.lin.weight.grad is None  # the real model is untouched


def test_ewc_uses_memory_of_past_environments_not_the_new_data():
    from clpr.methods.ewc import EWC

    class Lin(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.lin = torch.nn.Linear(3, 3)

        def forward(self, clouds):
            return ModelOutput(self.lin(clouds.mean(dim=1)))

    seen = []

    def memory_batches():
        seen.append("memory")
        yield SimpleNamespace(clouds=torch.randn(4, 8, 3), positives=None, negatives=None)

    teacher = Lin()
    ctx = StepContext(
        1,
        ("b",),
        Lin(),
        teacher,
        torch.device("cpu"),
        0,
        1,
        memory_batches=memory_batches,
        place_loss=lambda e, p, n: ((e**2).sum(), {}),
    )
    method = EWC(EWC.Params())
    method.before_step(ctx)
    assert seen == ["memory"] and set(method.fisher) == {"lin.weight", "lin.bias"}
    assert method.fisher["lin.weight"].abs().sum() > 0
    terms = method.loss_terms(None, None, ctx)
    assert terms["ewc"].item() > 0  # the new model differs from the anchor


def test_kdf_fusion_reuses_last_steps_descriptors_for_the_teacher_half_exactly():
    import copy

    torch.manual_seed(0)
    old_model = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(48, 5))

    class Net(torch.nn.Module):
        def __init__(self, inner):
            super().__init__()
            self.inner = inner

        def forward(self, clouds):
            return ModelOutput(self.inner(clouds))

    class Refuses(torch.nn.Module):  # a teacher that must not be run when the cache has it
        def forward(self, clouds):
            raise AssertionError("teacher recomputed")

    kdf = build_method("kdf", {})
    clouds = torch.randn(3, 16, 3)
    model = Net(old_model)
    kdf.before_step(_ctx())
    step1 = kdf.describe(model, None, clouds)
    teacher = copy.deepcopy(model)
    model.inner[1].weight.data += 1.0  # step 2 trains the model
    kdf.before_step(_ctx(teacher))
    fused = kdf.describe(model, Refuses(), clouds)
    torch.testing.assert_close(
        fused, torch.cat([teacher(clouds).embedding, model(clouds).embedding], 1), rtol=0, atol=0
    )
    torch.testing.assert_close(fused[:, :5], step1, rtol=0, atol=0)
    other = torch.randn(2, 16, 3)  # not seen last step: the teacher runs
    torch.testing.assert_close(kdf.describe(model, teacher, other)[:, :5], teacher(other).embedding)
