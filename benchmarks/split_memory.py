"""Peak memory and time of one training step with and without chunked backbone passes
(``batch.split``, clpr/engine/split.py).

Usage: python benchmarks/split_memory.py [--backbone pointnetvlad] [--batch 32] [--splits 0 8]

Each setting runs in its own process (peak RSS is a process high-water mark): a batch of real
`small` scans, the batch-all triplet loss on (anchor, positive, negative) thirds, backward, Adam
step; 2 threads; 1 warm-up and 2 timed steps.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path


def one_setting(backbone: str, batch: int, chunk: int, threads: int) -> dict:
    import torch

    sys.path.insert(0, str(Path(__file__).parent))
    from backbones import load_clouds

    from clpr.engine import split
    from clpr.models.build import build_backbone

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = build_backbone(backbone).train()
    optimizer = torch.optim.Adam(model.parameters(), 1e-4)
    clouds = load_clouds(batch)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

    def loss_of(embedding):
        a, p, n = embedding.chunk(3)
        k = min(len(a), len(p), len(n))
        d = torch.cdist(a[:k], p[:k]).diag() - torch.cdist(a[:k], n[:k]).diag()
        return torch.relu(d + 0.2).mean() + 1e-3 * embedding.square().mean()

    def step():
        optimizer.zero_grad(set_to_none=True)
        if chunk and chunk < batch:
            out, pending = split.forward(model, clouds, chunk)
            loss_of(out.embedding).backward()
            split.backward(pending)
        else:
            loss_of(model(clouds).embedding).backward()
        optimizer.step()

    step()
    start = time.perf_counter()
    for _ in range(2):
        step()
    seconds = (time.perf_counter() - start) / 2
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {
        "split": chunk,
        "seconds": seconds,
        "peak_mb": peak / 1024,
        "growth_mb": (peak - before) / 1024,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--backbone", default="pointnetvlad")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--splits", type=int, nargs="*", default=[0, 8])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(one_setting(args.backbone, args.batch, args.one, args.threads)))
        return
    print(f"{args.backbone}, batch {args.batch}, {args.threads} threads")
    print("| batch.split | s/step | peak RSS MB | RSS growth in the step MB |")
    print("|---|---|---|---|")
    for chunk in args.splits:
        cmd = [sys.executable, __file__, "--backbone", args.backbone, "--batch", str(args.batch),
               "--threads", str(args.threads), "--one", str(chunk)]  # fmt: skip
        r = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
        label = "0 (whole batch)" if not r["split"] else str(r["split"])
        print(f"| {label} | {r['seconds']:.2f} | {r['peak_mb']:.0f} | {r['growth_mb']:.0f} |")


if __name__ == "__main__":
    main()
