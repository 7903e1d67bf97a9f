"""KDF's distillation losses (clpr.losses.distillation) against hand computations, naive loops."""

import math

import pytest
import torch

from clpr.losses.distillation import (
    distance_scale,
    distribution_kd_loss,
    ranking_kd_loss,
    soft_ranks,
)


def _naive_ranks(emb, tau, exclude_query=False):
    """The paper's Eq.: R(q, i) = 1 + sum_{j != i} G(S(q, j) - S(q, i); tau), S = -distance."""
    n = len(emb)
    r = torch.ones(n, n, dtype=emb.dtype)
    for q in range(n):
        for i in range(n):
            if exclude_query and i == q:
                continue
            total = 1.0
            for j in range(n):
                if j == i or (exclude_query and j == q):
                    continue
                s_qj = -torch.linalg.vector_norm(emb[q] - emb[j])
                s_qi = -torch.linalg.vector_norm(emb[q] - emb[i])
                total = total + 1.0 / (1.0 + torch.exp(-(s_qj - s_qi) / tau))
            r[q, i] = total
    return r


def test_soft_ranks_include_j_equal_q_as_the_paper_by_a_naive_loop_with_gradients():
    torch.manual_seed(0)
    new = torch.randn(7, 3, dtype=torch.float64, requires_grad=True)
    old = torch.randn(7, 3, dtype=torch.float64)
    torch.testing.assert_close(soft_ranks(new, 0.3, chunk=3), _naive_ranks(new, 0.3))
    loss = ranking_kd_loss(new, old, 0.3)
    naive = (_naive_ranks(new, 0.3) - _naive_ranks(old, 0.3)).abs().sum() / 7**3
    assert loss.item() == pytest.approx(naive.item())
    (g1,) = torch.autograd.grad(loss, new)
    (g2,) = torch.autograd.grad(naive, new)
    assert torch.isfinite(g1).all()
    torch.testing.assert_close(g1, g2)


def test_the_j_equal_q_term_is_not_a_constant():
    # Two embeddings of 3 points that differ only in how far point 1 is from query 0: the j = q
    # term sigma(d_01 / tau) of R(0, 1) changes, so the paper's loss sees it; without j = q
    # (the earlier reading) R(0, 1) is the same because no other point lies between.
    a = torch.tensor([[0.0], [1.0], [5.0]], dtype=torch.float64)
    b = torch.tensor([[0.0], [2.0], [5.0]], dtype=torch.float64)
    with_q = soft_ranks(a, 0.5)[0, 1] - soft_ranks(b, 0.5)[0, 1]
    assert abs(with_q.item()) > 0.05
    expected = 1 / (1 + math.exp(-1 / 0.5)) - 1 / (1 + math.exp(-2 / 0.5))  # sigma(d/tau) terms
    j2 = 1 / (1 + math.exp(-(-5 + 1) / 0.5)) - 1 / (1 + math.exp(-(-5 + 2) / 0.5))
    assert with_q.item() == pytest.approx(expected + j2)
    torch.testing.assert_close(
        soft_ranks(a, 0.5, exclude_query=True), _naive_ranks(a, 0.5, exclude_query=True)
    )


def test_soft_ranks_approach_hard_ranks_at_low_temperature():
    emb = torch.tensor([[0.0], [1.0], [3.0], [7.0]])
    r = soft_ranks(emb, 1e-3)
    # from query 0: itself first (rank 1), then point 1 (2), 2 (3), 3 (4)
    assert r[0].round().tolist() == [1.0, 2.0, 3.0, 4.0]


def test_distance_scale_makes_the_ranking_loss_scale_free():
    torch.manual_seed(1)
    new, old = torch.randn(6, 4), torch.randn(6, 4)
    assert distance_scale(old).item() == pytest.approx(
        torch.cdist(old, old).sum().item() / 30, rel=1e-5
    )
    base = ranking_kd_loss(new, old, 0.1, "distance").item()
    assert ranking_kd_loss(new * 0.01, old * 0.01, 0.1, "distance").item() == pytest.approx(
        base, rel=1e-4
    )
    assert ranking_kd_loss(new * 0.01, old * 0.01, 0.1).item() < 0.5 * base


def test_symmetric_kl_is_half_of_both_kls_on_a_2x3_example():
    new = torch.tensor([[1.0, 0.0, -1.0], [0.5, 0.5, 0.0]])
    old = torch.tensor([[0.0, 0.5, 0.0], [2.0, 0.0, 0.0]])
    p, q = torch.softmax(new / 2, 1), torch.softmax(old / 2, 1)  # by hand, row by row
    kl_qp = [sum(q[r, d] * math.log(q[r, d] / p[r, d]) for d in range(3)) for r in range(2)]
    kl_pq = [sum(p[r, d] * math.log(p[r, d] / q[r, d]) for d in range(3)) for r in range(2)]
    skl = [0.5 * (a + b) for a, b in zip(kl_qp, kl_pq)]
    raw = {"scale": "none"}
    assert distribution_kd_loss(new, old, 2.0, "skl", **raw).item() == pytest.approx(
        float(sum(skl) / 2)
    )
    assert distribution_kd_loss(new, old, 2.0, "skl", "sum", **raw).item() == pytest.approx(
        float(sum(skl))
    )
    assert distribution_kd_loss(new, old, 2.0, "kl", **raw).item() == pytest.approx(
        float(sum(kl_qp) / 2)
    )
    m = (p + q) / 2
    js = [
        0.5
        * sum(
            q[r, d] * math.log(q[r, d] / m[r, d]) + p[r, d] * math.log(p[r, d] / m[r, d])
            for d in range(3)
        )
        for r in range(2)
    ]
    got = distribution_kd_loss(new, old, 2.0, "js", **raw).item()
    assert got == pytest.approx(float(sum(js) / 2), rel=1e-5) and 0 < got < math.log(2)
    assert distribution_kd_loss(old, old, 2.0, "skl").item() == pytest.approx(0.0, abs=1e-7)


def test_distribution_kd_relative_to_the_embedding_spread_does_not_vanish_on_unit_vectors():
    torch.manual_seed(0)
    old = torch.nn.functional.normalize(torch.randn(8, 256), dim=1)
    new = torch.nn.functional.normalize(old + 0.3 * torch.randn(8, 256) / 16, dim=1)
    raw = distribution_kd_loss(new, old, 2.0, scale="none").item()
    relative = distribution_kd_loss(new, old, 2.0, scale="embedding").item()
    assert raw < 1e-4 and relative > 100 * raw  # the fixed temperature sees almost nothing
    # and it is the raw loss of embeddings rescaled to a unit spread
    spread = old.std(dim=1, keepdim=True)
    assert relative == pytest.approx(
        distribution_kd_loss(new / spread, old / spread, 2.0, scale="none").item(), rel=1e-4
    )
