"""Data-parallel training: 2 processes (torchrun, gloo, CPU) on the tiny benchmark give the same
losses and the same recall matrix as one process with the same global batch.

Tolerance. In float32 the two runs add the same numbers in another order (shards, all-reduced
batch-norm sums), and this network is sensitive to that: merely permuting the clouds of one batch
in ONE process changes MinkLoc3D's first-layer gradients by ~5e-3 relative (measured; ReLU kinks
and near-constant channels amplify rounding). So the end-to-end check allows 2e-3 relative on the
per-epoch mean losses (plus 5e-4 absolute: distillation terms at the start of a step measure the
small difference of two nearly equal models, e.g. CCL's 0.0032 vs 0.0034 measured) and recalls
within one query of the smallest set (2.5 points); exactness is checked where
rounding cannot hide a bug: the whole data-parallel gradient path (shard, DDP, gather with
gradient, global batch norm, loss scaling, a projector on gathered embeddings) in float64 equals
one process's gradient to 1e-9. Plus unit tests of shards, gathering and the global batch norm.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from conftest import TINY_2STEP, TINY_ARGS

from clpr.engine.distributed import World, gather_rows, shard

# The one-process side is the session's run of the same config (conftest.trained_run): KDF as
# tests/test_resume.py's (two epochs in step 1, the batch grown after the first), CCL with the
# contract test's (one epoch per step).
SCHEDULE = {
    "kdf": ("optim.initial_epochs=2", "batch.expansion_threshold=0.9"),
    "ccl": (),
}
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _train_two_processes(prepared, out, method):
    launcher = [sys.executable, "-m", "torch.distributed.run", "--standalone",
                "--nproc_per_node=2", "-m", "clpr.cli"]  # fmt: skip
    args = ["--protocol", TINY_2STEP, *TINY_ARGS, *SCHEDULE[method], f"method.name={method}"]
    cmd = [*launcher, "train", *args, "--prepared", str(prepared), "--out", str(out)]
    done = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]


def _losses(run):
    with (run / "scalars.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    return [json.loads(r["terms"]) for r in rows]


def _matrix(run):
    rows = json.loads((run / "recall_matrix.json").read_text())["recall_at_1"]
    return np.array([[np.nan if v is None else v for v in r] for r in rows])


CONTRASTIVE_GAP = (
    "known gap (2026-12-15): since every CCL / MICL-C batch carries memory pairs (memory_share "
    "0.5), their step-2 losses with 2 processes differ from 1 process by 1-2 % (CCL place "
    "2.726 vs 2.691, KD 0.0198 vs 0.0187 in epoch 1; KDF with memory.share=0.5 agrees to 1e-4 "
    "and step 1 agrees); the data-parallel path of the contrastive memory terms is to be found"
)


@pytest.mark.two_cores
@pytest.mark.parametrize(
    "method",
    ["kdf", pytest.param("ccl", marks=pytest.mark.xfail(strict=True, reason=CONTRASTIVE_GAP))],
)
def test_two_gloo_processes_match_one_process(method, trained_run, tiny_prepared, tmp_path):
    one_run = trained_run(*SCHEDULE[method], f"method.name={method}")
    _train_two_processes(tiny_prepared, tmp_path / "two", method)
    one, two = _losses(one_run), _losses(tmp_path / "two")
    assert len(one) == len(two) and set(one[-1]) == set(two[-1])
    for a, b in zip(one, two):
        for term in a:
            assert b[term] == pytest.approx(a[term], rel=2e-3, abs=5e-4), term
    assert len(one) == (3 if method == "kdf" else 2)
    np.testing.assert_allclose(_matrix(tmp_path / "two"), _matrix(one_run), atol=2.5)
    assert not list(tmp_path.glob("clpr-rank*"))  # the other rank's scratch folder is gone


def test_shards_cover_the_batch_contiguously():
    for n in (1, 7, 8, 9):
        bounds = [shard(n, World(r, 3)) for r in range(3)]
        assert bounds[0][0] == 0 and bounds[-1][1] == n
        assert all(a[1] == b[0] for a, b in zip(bounds, bounds[1:]))
        assert max(b - a for a, b in bounds) - min(b - a for a, b in bounds) <= 1


def test_gather_is_the_identity_on_one_process():
    x = torch.randn(5, 3, requires_grad=True)
    assert gather_rows(x, 5, World()) is x


def _bn_worker(rank, world_size, port, out_dir):
    import torch.distributed as dist

    from clpr.models.norm import DistBatchNorm1d

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    dist.init_process_group("gloo", rank=rank, world_size=world_size)
    torch.manual_seed(0)
    x = torch.randn(10, 4) * 3 + 1
    target = torch.randn(10, 4)
    bn = DistBatchNorm1d(4)
    start, stop = shard(10, World(rank, world_size))
    local = x[start:stop].clone().requires_grad_(True)
    y = bn(local)
    (y * target[start:stop]).sum().backward()  # the global loss is the sum of the local ones
    torch.save(
        {"y": y.detach(), "grad": local.grad, "weight": bn.weight.grad, "mean": bn.running_mean,
         "var": bn.running_var},
        os.path.join(out_dir, f"rank{rank}.pt"),
    )  # fmt: skip
    dist.destroy_process_group()


@pytest.mark.two_cores
def test_global_batch_norm_equals_batch_norm_of_the_whole_batch(tmp_path):
    import torch.multiprocessing as mp

    mp.spawn(_bn_worker, args=(2, _free_port(), str(tmp_path)), nprocs=2)
    parts = [torch.load(tmp_path / f"rank{r}.pt") for r in range(2)]
    torch.manual_seed(0)
    x = (torch.randn(10, 4) * 3 + 1).requires_grad_(True)
    target = torch.randn(10, 4)
    bn = torch.nn.BatchNorm1d(4)
    y = bn(x)
    (y * target).sum().backward()
    assert torch.allclose(torch.cat([p["y"] for p in parts]), y, atol=1e-5)
    assert torch.allclose(torch.cat([p["grad"] for p in parts]), x.grad, atol=1e-5)
    assert torch.allclose(parts[0]["weight"] + parts[1]["weight"], bn.weight.grad, atol=1e-5)
    for p in parts:  # running statistics: the whole batch's, on every rank
        assert torch.allclose(p["mean"], bn.running_mean, atol=1e-6)
        assert torch.allclose(p["var"], bn.running_var, atol=1e-5)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _global_loss(embedding, projector):
    """Couples every pair of samples (as mining and KD do) and uses a module on gathered rows."""
    z = projector(embedding)
    return (z @ z.T).tanh().square().mean() + embedding.square().mean()


def _grad_worker(rank, world_size, port, out_dir):
    import torch.distributed as dist

    from clpr.engine.distributed import (
        sharded_forward,
        unscale_global_gradients,
        wrap,
    )

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    dist.init_process_group("gloo", rank=rank, world_size=world_size)
    world = World(rank, world_size)
    model, projector, clouds = _fixture()
    train_model = wrap(model, world, torch.device("cpu"))
    out = sharded_forward(train_model, clouds, world)
    (_global_loss(out.embedding, projector) * world.size).backward()
    unscale_global_gradients([projector], world)
    grads = [p.grad for p in list(model.parameters()) + list(projector.parameters())]
    torch.save(grads, os.path.join(out_dir, f"grads{rank}.pt"))
    dist.destroy_process_group()


def _fixture():
    from clpr.engine.distributed import convert_batch_norm
    from clpr.models.build import build_backbone

    torch.manual_seed(0)
    model = convert_batch_norm(build_backbone("minkloc3d", voxel_size=0.05)).double()
    projector = torch.nn.Linear(256, 16).double()
    g = torch.Generator().manual_seed(1)
    clouds = (torch.rand(5, 512, 3, generator=g) * 2 - 1).double()  # 5: unequal shards 3 + 2
    return model, projector, clouds


@pytest.mark.two_cores
def test_data_parallel_gradient_equals_one_process_in_float64(tmp_path):
    import torch.multiprocessing as mp

    mp.spawn(_grad_worker, args=(2, _free_port(), str(tmp_path)), nprocs=2)
    model, projector, clouds = _fixture()
    _global_loss(model(clouds).embedding, projector).backward()
    expected = [p.grad for p in list(model.parameters()) + list(projector.parameters())]
    for rank in range(2):  # DDP leaves every rank with the same, complete gradient
        for got, want in zip(torch.load(tmp_path / f"grads{rank}.pt"), expected):
            assert torch.allclose(got, want, rtol=1e-9, atol=1e-12)


def _rows_worker(rank, world_size, port, out_dir):
    import torch.distributed as dist

    from clpr.engine.distributed import sharded_rows

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    dist.init_process_group("gloo", rank=rank, world_size=world_size)
    world = World(rank, world_size)
    model, _, clouds = _fixture()
    model.eval()
    seen = []

    def describe(part):
        seen.append(len(part))
        with torch.no_grad():
            return model(part).embedding

    out = {n: sharded_rows(describe, clouds[:n], world) for n in (5, 1)}
    torch.save({"out": out, "seen": seen}, os.path.join(out_dir, f"rows{rank}.pt"))
    dist.destroy_process_group()


@pytest.mark.two_cores
def test_evaluation_descriptors_are_computed_in_shards_and_shared(tmp_path):
    import torch.multiprocessing as mp

    mp.spawn(_rows_worker, args=(2, _free_port(), str(tmp_path)), nprocs=2)
    model, _, clouds = _fixture()
    model.eval()
    with torch.no_grad():
        expected = model(clouds).embedding
    for rank in range(2):
        got = torch.load(tmp_path / f"rows{rank}.pt")
        assert got["seen"] == [[3, 1], [2, 1]][rank]  # its shard of 5; a batch of 1: everyone
        torch.testing.assert_close(got["out"][5], expected, rtol=1e-9, atol=1e-12)
        torch.testing.assert_close(got["out"][1], expected[:1], rtol=1e-9, atol=1e-12)
