"""The pure-PyTorch sparse convolution against dense conv3d / conv_transpose3d (same weights ->
same outputs and gradients), and invariance to the order of input points."""

import pytest
import torch
import torch.nn.functional as F

from clpr.models.sparse import (
    SparseConv3d,
    SparseConvTranspose3d,
    global_avg_pool,
    global_max_pool,
    quantize,
)
from clpr.models.sparse.coords import CoordinateContext, SparseTensor


def _grid(seed=0, batch=2, channels=3, side=6, density=0.4):
    g = torch.Generator().manual_seed(seed)
    mask = torch.rand(batch, side, side, side, generator=g) < density
    dense = torch.randn(batch, channels, side, side, side, generator=g, dtype=torch.float64)
    dense = dense * mask[:, None]
    coords = torch.nonzero(mask)
    feats = dense.permute(0, 2, 3, 4, 1)[mask]
    return dense, mask, coords, feats


def _sparse(coords, feats):
    ctx = CoordinateContext()
    ctx.add_level(1, coords)
    return SparseTensor(feats, 1, ctx)


def _at(dense, coords, stride):
    c = coords
    return dense[c[:, 0], :, c[:, 1] // stride, c[:, 2] // stride, c[:, 3] // stride]


@pytest.mark.parametrize("k", [1, 3, 5])
def test_submanifold_conv_matches_dense_forward_and_backward(k):
    dense, mask, coords, feats = _grid()
    conv = SparseConv3d(3, 4, k).double()
    x = feats.clone().requires_grad_()
    out = conv(_sparse(coords, x)).feats
    w = conv.weight.detach().reshape(k, k, k, 3, 4).permute(4, 3, 0, 1, 2).clone().requires_grad_()
    dense_in = dense.clone().requires_grad_()
    ref = F.conv3d(dense_in, w, padding=k // 2).permute(0, 2, 3, 4, 1)[mask]
    torch.testing.assert_close(out, ref)
    g = torch.randn_like(out)
    (out * g).sum().backward()
    (ref * g).sum().backward()
    torch.testing.assert_close(x.grad, dense_in.grad.permute(0, 2, 3, 4, 1)[mask])
    torch.testing.assert_close(conv.weight.grad, w.grad.permute(2, 3, 4, 1, 0).reshape(k**3, 3, 4))


@pytest.mark.parametrize("in_channels, k", [(1, 5), (4, 3)])
@pytest.mark.parametrize("path", ["columns", "pairs"])
def test_few_channel_conv_matches_dense_on_either_path(monkeypatch, in_channels, k, path):
    """The single-channel 5^3 stem and a 4-channel 3^3 conv, as one matmul over gathered
    columns and as gather-matmul-scatter per offset; coordinates given in shuffled order (the
    neighbour table then writes each cloud's rows through an index, not a slice)."""
    from clpr.models.sparse import conv as conv_module

    monkeypatch.setattr(conv_module, "COLUMNS_LIMIT", 128 if path == "columns" else 0)
    dense, mask, coords, feats = _grid(seed=3, batch=3, channels=in_channels, side=7)
    order = torch.randperm(len(coords), generator=torch.Generator().manual_seed(0))
    conv = SparseConv3d(in_channels, 6, k).double()
    x = feats[order].clone().requires_grad_()
    out = conv(_sparse(coords[order], x)).feats
    shape = (k, k, k, in_channels, 6)
    w = conv.weight.detach().reshape(shape).permute(4, 3, 0, 1, 2).clone().requires_grad_()
    dense_in = dense.clone().requires_grad_()
    ref = F.conv3d(dense_in, w, padding=k // 2).permute(0, 2, 3, 4, 1)[mask][order]
    torch.testing.assert_close(out, ref)
    g = torch.randn_like(out)
    (out * g).sum().backward()
    (ref * g).sum().backward()
    torch.testing.assert_close(x.grad, dense_in.grad.permute(0, 2, 3, 4, 1)[mask][order])
    expected = w.grad.permute(2, 3, 4, 1, 0).reshape(k**3, in_channels, 6)
    torch.testing.assert_close(conv.weight.grad, expected)


def test_kernel_maps_without_a_dense_grid_are_the_same(monkeypatch):
    """A cloud whose bounding box exceeds the grid limit is searched offset by offset: the
    same maps, cloud by cloud, as the dense grid gives."""
    from clpr.models.sparse import coords as coords_module

    _, _, coords, _ = _grid(seed=4, batch=3, side=8)
    dense = CoordinateContext()
    dense.add_level(1, coords)
    monkeypatch.setattr(coords_module, "_GRID_LIMIT", 100)  # every 10^3-cell box too big
    searched = CoordinateContext()
    searched.add_level(1, coords)
    assert torch.equal(dense.neighbour_table(1, 3), searched.neighbour_table(1, 3))
    for (a, b), (c, d) in zip(dense.kernel_map(1, 3).pairs, searched.kernel_map(1, 3).pairs):
        assert (a is None and c is None) or (torch.equal(a, c) and torch.equal(b, d))


def test_strided_and_transposed_conv_match_dense():
    dense, mask, coords, feats = _grid(seed=1)
    x = feats.clone().requires_grad_()
    down, up = SparseConv3d(3, 5, 2, stride=2).double(), SparseConvTranspose3d(5, 3).double()
    mid = down(_sparse(coords, x))
    out = up(mid)
    wd = down.weight.detach().reshape(2, 2, 2, 3, 5).permute(4, 3, 0, 1, 2).clone().requires_grad_()
    wu = up.weight.detach().reshape(2, 2, 2, 5, 3).permute(3, 4, 0, 1, 2).clone().requires_grad_()
    dense_in = dense.clone().requires_grad_()
    dmid = F.conv3d(dense_in, wd, stride=2)
    torch.testing.assert_close(mid.feats, _at(dmid, mid.coords, 2))
    # The transposed conv writes onto the existing fine coordinates only (MinkowskiEngine): mask
    # the coarse grid to the occupied sites before comparing.
    occupied = torch.zeros_like(dmid[:, :1])
    c = mid.coords
    occupied[c[:, 0], 0, c[:, 1] // 2, c[:, 2] // 2, c[:, 3] // 2] = 1
    dout = F.conv_transpose3d(dmid * occupied, wu, stride=2)
    ref = dout.permute(0, 2, 3, 4, 1)[mask]
    torch.testing.assert_close(out.feats, ref)
    g = torch.randn_like(ref)
    (out.feats * g).sum().backward()
    (ref * g).sum().backward()
    torch.testing.assert_close(x.grad, dense_in.grad.permute(0, 2, 3, 4, 1)[mask])
    torch.testing.assert_close(down.weight.grad, wd.grad.permute(2, 3, 4, 1, 0).reshape(8, 3, 5))
    torch.testing.assert_close(up.weight.grad, wu.grad.permute(2, 3, 4, 0, 1).reshape(8, 5, 3))


def test_gradcheck_of_the_custom_backward():
    _, _, coords, feats = _grid(seed=2, side=4, channels=2)
    conv = SparseConv3d(2, 2, 3).double()
    x0 = _sparse(coords, feats)

    def f(x, w):
        from clpr.models.sparse.conv import sparse_conv

        return sparse_conv(x, w, x0.ctx.kernel_map(1, 3))

    assert torch.autograd.gradcheck(
        f, (feats.clone().requires_grad_(), conv.weight.detach().clone().requires_grad_())
    )

    def columns(x, w):  # the few-channel path
        from clpr.models.sparse.conv import columns_conv

        return columns_conv(x, w, x0.ctx.neighbour_table(1, 3))

    assert torch.autograd.gradcheck(
        columns, (feats.clone().requires_grad_(), conv.weight.detach().clone().requires_grad_())
    )


def test_point_order_does_not_change_the_output():
    torch.manual_seed(0)
    clouds = torch.rand(2, 500, 3) * 2 - 1
    conv = SparseConv3d(1, 8, 3)
    perm = torch.randperm(500)

    def pooled(c):
        q = quantize(c, 0.1)
        y = conv(q.tensor)
        return global_avg_pool(y, 2), global_max_pool(y.feats, y.batch, 2)

    a, b = pooled(clouds), pooled(clouds[:, perm])
    torch.testing.assert_close(a[0], b[0])
    torch.testing.assert_close(a[1], b[1])


def test_quantize_unique_voxels_per_cloud():
    clouds = torch.tensor(
        [
            [[0.001, 0.001, 0.001], [0.004, 0.002, 0.003], [0.5, 0.5, 0.5]],
            [[0.001, 0.001, 0.001], [0.9, -0.9, 0.0], [0.9, -0.9, 0.0]],
        ]
    )
    q = quantize(clouds, 0.01)
    assert len(q.tensor.coords) == 4  # two voxels in each cloud
    assert q.point_to_voxel[0] == q.point_to_voxel[1] and q.point_to_voxel[4] == q.point_to_voxel[5]
    assert q.tensor.coords[:, 0].tolist().count(0) == 2


def test_quantize_reuses_the_last_result_only_for_the_same_unchanged_tensor():
    clouds = torch.rand(2, 64, 3) * 2 - 1
    first = quantize(clouds, 0.1)
    assert quantize(clouds, 0.1) is first  # student then teacher: one quantisation
    assert quantize(clouds, 0.2) is not first  # another voxel size
    again = quantize(clouds, 0.1)
    assert quantize(clouds.clone(), 0.1) is not again  # equal values, another tensor
    clouds.mul_(0.5)  # modified in place: recomputed, and from the new values
    changed = quantize(clouds, 0.1)
    assert changed is not again
    assert torch.equal(changed.points[:, 1:], clouds.reshape(-1, 3) / 0.1)


def test_teacher_and_student_sharing_coordinates_give_the_same_outputs():
    from clpr.models.build import build_backbone
    from clpr.models.sparse import coords

    torch.manual_seed(0)
    clouds = torch.rand(3, 256, 3) * 2 - 1
    model = build_backbone("minkloc3d", voxel_size=0.05).eval()
    with torch.no_grad():
        model(clouds)
        shared = model(clouds).embedding  # reuses the first call's coordinates and maps
        coords._last_quantized = None
        fresh = model(clouds).embedding
    assert torch.equal(shared, fresh)


def test_invalid_configurations_are_refused():
    with pytest.raises(ValueError, match="odd kernel"):
        SparseConv3d(1, 1, 2)
    with pytest.raises(ValueError, match="kernel_size=2, stride=2"):
        SparseConv3d(1, 1, 3, stride=2)
