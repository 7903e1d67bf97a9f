"""Mixed precision: the config's choice, bf16 backbones against fp32 (finite, close, fp32
embeddings), and the fp32 paths unchanged against the previous implementations."""

import pytest
import torch

from clpr import registry
from clpr.config import load_config
from clpr.errors import ClprError
from clpr.models import precision
from clpr.models.build import build_backbone
from clpr.models.precision import resolve_precision, set_precision
from clpr.models.sparse import SparseConv3d, pointvoxel, quantize

BACKBONES = registry.names("backbones")
SMALL = {"pointnetvlad": {"num_points": 1024}}
# TransLoc3D's attention backward under emulated bf16 (CPUs without AVX512-BF16) takes 22 s at
# 1024 points and 11 s at 512 on one AVX2 core; the cosine to fp32 is the same (0.99997).
POINTS = {"transloc3d": 512}


def _clouds(batch=4, points=1024, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(batch, points, 3, generator=g) * 2 - 1


def test_config_precision_is_validated_and_resolved(monkeypatch):
    assert load_config().precision in precision.PRECISIONS
    with pytest.raises(ClprError, match="precision"):
        load_config(overrides=["precision=fp16"])
    cpu = torch.device("cpu")
    assert resolve_precision("fp32", cpu) is None
    assert resolve_precision("bf16", cpu) is torch.bfloat16
    monkeypatch.setattr(precision, "native_bf16", lambda device: False)
    assert resolve_precision("auto", cpu) is None
    monkeypatch.setattr(precision, "native_bf16", lambda device: True)
    assert resolve_precision("auto", cpu) is torch.bfloat16
    with pytest.raises(ClprError, match="config key 'precision'"):
        resolve_precision("half", cpu)


@pytest.mark.parametrize("name", BACKBONES)
def test_every_backbone_honours_the_precision(name):
    model_cls = type(build_backbone(name, **SMALL.get(name, {})))
    assert getattr(model_cls.forward, "autocast", False), f"{name}: forward not autocast-aware"


@pytest.mark.parametrize("name", BACKBONES)
def test_bf16_forward_and_backward_are_finite_and_close_to_fp32(name):
    torch.manual_seed(0)
    model = build_backbone(name, **SMALL.get(name, {}))
    clouds = _clouds(points=POINTS.get(name, 1024))
    model.eval()  # batch statistics of 4 clouds would amplify the rounding
    with torch.no_grad():
        ref = model(clouds).embedding
        set_precision(model, torch.bfloat16)
        low = model(clouds).embedding
    assert low.dtype == torch.float32  # losses and distances see fp32 embeddings
    assert torch.isfinite(low).all()
    cos = torch.nn.functional.cosine_similarity(ref, low, dim=1)
    assert cos.min() > 0.98, f"{name}: bf16 cosine to fp32 {cos.min():.4f}"
    model.train()
    model(clouds).embedding.square().sum().backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert all(p.dtype == torch.float32 for p in model.parameters())  # fp32 master weights


def test_bf16_sparse_conv_accumulates_in_fp32_and_is_close():
    torch.manual_seed(0)
    q = quantize(_clouds(2, 2048), 0.05)
    conv = SparseConv3d(1, 16, 3)
    x = q.tensor.with_feats(torch.randn(len(q.tensor.feats), 1, requires_grad=True))
    ref = conv(x).feats
    with torch.autocast("cpu", dtype=torch.bfloat16):
        low = conv(x).feats
    assert low.dtype == torch.float32
    torch.testing.assert_close(low, ref, atol=0.05, rtol=0.02)
    low.square().sum().backward()
    assert torch.isfinite(x.feats.grad).all() and torch.isfinite(conv.weight.grad).all()


def _reference_voxel_to_point(x, points):
    """The previous implementation: gather the 8 corner features and weight them densely."""
    s = x.stride
    rel = points[:, 1:] / s - 0.5
    base = torch.floor(rel)
    frac = rel - base
    weights, indices = [], []
    for corner in pointvoxel._CORNERS:
        c = (base.to(torch.int64) + corner) * s
        idx = x.ctx.lookup(s, torch.cat([points[:, :1].to(torch.int64), c], dim=1))
        w = torch.prod(torch.where(corner.bool(), frac, 1 - frac), dim=1)
        weights.append(torch.where(idx >= 0, w, torch.zeros_like(w)))
        indices.append(idx.clamp(min=0))
    w = torch.stack(weights, dim=1)
    w = w / w.sum(dim=1, keepdim=True).clamp(min=1e-8)
    flat = torch.stack(indices, dim=1).reshape(-1)
    gathered = x.feats.index_select(0, flat).reshape(len(points), 8, -1)
    return (gathered * w[:, :, None].to(gathered.dtype)).sum(dim=1)


def test_sparse_interpolation_equals_the_dense_gather():
    q = quantize(_clouds(2, 2048, seed=3), 0.05)
    ctx = q.tensor.ctx
    ctx.down_map(1)  # stride 2 exists
    for stride in (1, 2):
        n = len(ctx.coords(stride))
        feats = torch.randn(n, 5, dtype=torch.float64, requires_grad=True)
        x = q.tensor.with_feats(feats)
        x = type(x)(feats, stride, ctx)
        grad = torch.randn(len(q.points), 5, dtype=torch.float64)
        new = pointvoxel.voxel_to_point(x, q.points)
        (g_new,) = torch.autograd.grad(new, feats, grad)
        old = _reference_voxel_to_point(x, q.points)
        (g_old,) = torch.autograd.grad(old, feats, grad)
        torch.testing.assert_close(new, old)
        torch.testing.assert_close(g_new, g_old)


def test_logg3d_fp32_output_and_gradients_unchanged(monkeypatch):
    from clpr.models.backbones import logg3d

    def run():
        torch.manual_seed(0)
        model = build_backbone("logg3d").eval()  # no dropout draws
        out = model(_clouds(2, 1024, seed=5)).embedding
        out.square().sum().backward()
        return out.detach(), model.net.stem[0][0].weight.grad.clone()

    new_out, new_grad = run()
    monkeypatch.setattr(logg3d, "voxel_to_point", _reference_voxel_to_point)
    old_out, old_grad = run()
    torch.testing.assert_close(new_out, old_out, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(new_grad, old_grad, atol=1e-5, rtol=1e-4)


def test_bf16_netvlad_keeps_the_residuals_a_trained_model_makes_small():
    """NetVLAD's residual sum_i a_ik (x_i - c_k) is the difference of two large, nearly equal
    sums once features sit near their centres, as a trained model's do; in bf16 it was mostly
    rounding (a trained TransLoc3D's bf16 descriptors were 18 % off its fp32 ones)."""
    from clpr.models.heads import NetVLAD

    torch.manual_seed(0)
    head = NetVLAD(32, cluster_size=4, output_dim=16).eval()
    with torch.no_grad():
        head.cluster_weights2.fill_(1.0)  # every centre at (1, ..., 1)
    feats = 1.0 + 0.01 * torch.randn(2 * 600, 32)  # two clouds of 600 points near it
    segment = torch.arange(2).repeat_interleave(600)
    with torch.no_grad():
        ref = head(feats, segment, 2)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            low = head(feats, segment, 2)
    relative = (low.float() - ref).norm(dim=1) / ref.norm(dim=1)
    assert relative.max() < 0.02, f"bf16 NetVLAD {relative.max():.3f} off fp32"
