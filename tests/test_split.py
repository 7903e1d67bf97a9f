"""Chunked backbone passes (batch.split): the same parameter gradients as running the chunks with
a graph, batch-norm statistics counted once, dropout masks replayed, and an engine run that
matches its memory-hungry equivalent."""

import copy

import pytest
import torch
from conftest import TINY_2STEP
from torch import nn

from clpr.engine import split
from clpr.errors import ClprError
from clpr.models.build import build_backbone
from clpr.models.output import ModelOutput


class Toy(nn.Module):
    """Per-point MLP with batch norm and dropout, max-pooled: the parts that make a split hard."""

    def __init__(self) -> None:
        super().__init__()
        self.point = nn.Sequential(nn.Linear(3, 16), nn.ReLU(), nn.Dropout(0.3))
        self.norm = nn.BatchNorm1d(16)
        self.head = nn.Linear(16, 8)

    def forward(self, clouds):
        x = self.point(clouds).amax(dim=1)
        return ModelOutput(self.head(self.norm(x)))


def _loss(embedding):  # couples every row with every other one, as batch-all mining does
    return (embedding @ embedding.T).tanh().sum() + embedding.square().sum()


def _chunked_with_graph(model, clouds, chunk):
    return torch.cat([model(c).embedding for c in torch.split(clouds, chunk)])


def _grads(model):
    return {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}


def test_split_gradients_equal_chunks_with_a_graph_and_statistics_count_once():
    torch.manual_seed(0)
    reference = Toy().double().train()
    model = copy.deepcopy(reference)
    clouds = torch.randn(10, 32, 3, dtype=torch.float64)

    torch.manual_seed(1)
    _loss(_chunked_with_graph(reference, clouds, 4)).backward()
    after_reference = torch.rand(1)  # the RNG stream after the step

    torch.manual_seed(1)
    out, pending = split.forward(model, clouds, 4)
    _loss(out.embedding).backward()
    split.backward(pending)
    after_split = torch.rand(1)

    ref, got = _grads(reference), _grads(model)
    assert ref.keys() == got.keys() and len(ref) == 6
    for name in ref:
        torch.testing.assert_close(got[name], ref[name], rtol=1e-12, atol=1e-12)
    for (name, a), b in zip(reference.named_buffers(), model.buffers()):
        torch.testing.assert_close(b, a, rtol=0, atol=0, msg=name)  # one update per chunk
    assert model.norm.num_batches_tracked.item() == 3
    assert after_split.item() == after_reference.item()


def test_split_minkloc3d_gradients_match_in_float32():
    torch.manual_seed(0)
    reference = build_backbone("minkloc3d", feature_size=32).train()
    model = copy.deepcopy(reference)
    clouds = torch.rand(6, 1024, 3) * 2 - 1
    _loss(_chunked_with_graph(reference, clouds, 2)).backward()
    out, pending = split.forward(model, clouds, 2)
    _loss(out.embedding).backward()
    split.backward(pending)
    ref, got = _grads(reference), _grads(model)
    assert ref.keys() == got.keys()
    for name in ref:
        torch.testing.assert_close(got[name], ref[name], rtol=1e-4, atol=1e-6)


def test_an_engine_run_with_split_equals_the_same_chunks_run_with_a_graph(
    tiny_prepared, tmp_path, monkeypatch
):
    import json

    from clpr.config import load_config
    from clpr.engine import train
    from clpr.engine.train import run_protocol
    from clpr.protocol import load_protocol

    args = ["optim.epochs=1", "batch.initial=8", "memory.pairs=8", "eval.batch=64",
            "backbone.params.voxel_size=0.03"]  # fmt: skip
    split_cfg = load_config(None, args + ["method.name=kdf", "batch.split=3"])
    run_protocol(split_cfg, load_protocol(TINY_2STEP), tiny_prepared, tmp_path / "split",
                 progress=False)  # fmt: skip
    # the reference: the whole graph of the same 3-cloud chunks kept at once
    monkeypatch.setattr(
        train.ddp, "sharded_forward", lambda m, x, w: ModelOutput(_chunked_with_graph(m, x, 3))
    )
    whole_cfg = load_config(None, args + ["method.name=kdf"])
    run_protocol(whole_cfg, load_protocol(TINY_2STEP), tiny_prepared, tmp_path / "graph",
                 progress=False)  # fmt: skip

    def losses(run):
        import csv

        with (run / "scalars.csv").open(newline="") as handle:
            return [json.loads(r["terms"]) for r in csv.DictReader(handle)]

    def matrix(run):
        rows = json.loads((run / "recall_matrix.json").read_text())["recall_at_1"]
        return [float("nan") if v is None else v for row in rows for v in row]

    split_losses, graph_losses = losses(tmp_path / "split"), losses(tmp_path / "graph")
    assert [set(r) for r in split_losses] == [set(r) for r in graph_losses]
    for a, b in zip(split_losses, graph_losses):
        for term in a:
            assert a[term] == pytest.approx(b[term], rel=1e-3, abs=1e-5), term
    assert matrix(tmp_path / "split") == pytest.approx(
        matrix(tmp_path / "graph"), abs=2.5, nan_ok=True
    )


def test_split_is_refused_with_data_parallel_training(tiny_prepared, tmp_path, monkeypatch):
    from clpr.config import load_config
    from clpr.engine import loop
    from clpr.engine.distributed import World
    from clpr.protocol import load_protocol

    monkeypatch.setattr(loop.ddp, "world_from_env", lambda: World(rank=0, size=2))
    cfg = load_config(None, ["batch.split=4"])
    with pytest.raises(ClprError, match="config key 'batch.split'.*data-parallel"):
        loop.ContinualRun(cfg, load_protocol(TINY_2STEP), tiny_prepared, tmp_path / "run")
