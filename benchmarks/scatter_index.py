"""What the index dtype of ``index_add_`` costs the few-channel (columns) convolution's backward.

Usage: python benchmarks/scatter_index.py [--threads 1] [--batch 16] [--voxel-size 0.01]
           [--repeats 5]

Two measurements on one thread: ``index_add_`` of 27 offsets x N voxels over rows of 4 channels
and of 1 channel, with an int32 and an int64 index; and LoGG3D-Net's 4-channel 3^3 stem
(``columns_conv``, forward + backward on a batch of real synthetic scans) with the scatter index
as ``conv._scatter_index`` makes it and with the int32 table as it is. The gradients of both
must be the same bits (printed).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _seconds(fn, repeats: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def scatter_rows(voxels: int, repeats: int) -> None:
    index = torch.randint(0, voxels + 1, (27 * voxels,)).sort().values
    print(f"index_add_ of {len(index) / 1e6:.2f} M rows into {voxels + 1} (ms):")
    for channels in (4, 1):
        shape = (voxels + 1, channels) if channels > 1 else (voxels + 1,)
        out, src = torch.zeros(shape), torch.randn((len(index),) + shape[1:])
        for dtype in (torch.int32, torch.int64):
            idx = index.to(dtype)
            ms = 1e3 * _seconds(lambda o=out, i=idx, v=src: o.index_add_(0, i, v), repeats)
            print(f"  {channels} channel(s), {str(dtype).split('.')[1]} index: {ms:.1f}")


def stem(batch: int, voxel_size: float, repeats: int) -> None:
    from backbones import load_clouds

    from clpr.models.sparse import conv
    from clpr.models.sparse.coords import _quantize

    torch.manual_seed(0)
    table = _quantize(load_clouds(batch), voxel_size).tensor.ctx.neighbour_table(1, 3)
    feats = torch.randn(table.shape[1], 4, requires_grad=True)
    weight = torch.randn(27, 4, 32, requires_grad=True)

    def step():
        feats.grad = weight.grad = None
        conv.columns_conv(feats, weight, table).square().sum().backward()
        return feats.grad.clone(), weight.grad.clone()

    chosen = conv._scatter_index
    results = {}
    for label, index in (("int32 table", lambda t, c: t.view(-1)), ("_scatter_index", chosen)):
        conv._scatter_index = index
        try:
            results[label] = (_seconds(step, repeats), step())
        finally:
            conv._scatter_index = chosen
    print(f"\n4-channel 3^3 stem, batch {batch}, {table.shape[1]} voxels, forward + backward (s):")
    for label, (seconds, _) in results.items():
        print(f"  {label}: {seconds:.3f}")
    (a, b), (c, d) = (r[1] for r in results.values())
    print(f"  same gradients: {torch.equal(a, c) and torch.equal(b, d)}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--voxel-size", type=float, default=0.01)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    scatter_rows(50_000, args.repeats)
    stem(args.batch, args.voxel_size, args.repeats)


if __name__ == "__main__":
    main()
