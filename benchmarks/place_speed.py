"""Place recognition speed: scans/s to describe, and exact faiss queries/s against databases of
10k, 100k and 1M descriptors (random synthetic descriptors for the large ones), with memory.

Usage: python benchmarks/place_speed.py [--dim 256] [--threads 2] [--run RUN_DIR]

``--run``: describe real `small` test scans with that run's model (its fusion included); without
it a fresh MinkLoc3D is timed (the same cost: weights do not change the speed).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np
import torch


def describe_rate(run: Path | None, batch: int = 32, n: int = 128) -> tuple[float, int]:
    sys.path.insert(0, str(Path(__file__).parent))
    from backbones import load_clouds

    from clpr.place import PlaceRecognizer

    clouds = load_clouds(n).numpy()
    if run is not None:
        recognizer = PlaceRecognizer.from_run(run, device="cpu")
    else:
        from clpr.methods.base import build_method
        from clpr.models.build import build_backbone

        model = build_backbone("minkloc3d", voxel_size=0.02)
        recognizer = PlaceRecognizer(build_method("finetune", {}), model)
    recognizer.describe(clouds[:batch], batch)  # warm-up
    start = time.perf_counter()
    out = recognizer.describe(clouds, batch)
    return n / (time.perf_counter() - start), out.shape[1]


def query_rates(sizes, dim: int, batch: int = 256) -> list[tuple]:
    from clpr.place import PlaceDatabase

    rng = np.random.default_rng(0)
    rows = []
    for size in sizes:
        descriptors = rng.standard_normal((size, dim), dtype=np.float32)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        start = time.perf_counter()
        db = PlaceDatabase(descriptors)
        build_s = time.perf_counter() - start
        queries = descriptors[rng.integers(0, size, batch)] + 0.01
        db.search(queries[:1], 1)
        start, single = time.perf_counter(), 0
        while time.perf_counter() - start < 2.0:  # one query at a time (a robot's loop)
            db.search(queries[single % batch : single % batch + 1], 5)
            single += 1
        one_qps = single / (time.perf_counter() - start)
        start = time.perf_counter()
        dist, idx = db.search(queries, 5)
        batch_qps = batch / (time.perf_counter() - start)
        assert (idx[:, 0] >= 0).all()
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        rows.append(
            (size, build_s, one_qps, batch_qps, descriptors.nbytes / 2**20, (peak - before) / 1024)
        )
        del db, descriptors
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--dim", type=int, default=256)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--run", type=Path, default=None)
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000, 1_000_000])
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    import faiss

    faiss.omp_set_num_threads(args.threads)
    rate, dim = describe_rate(args.run)
    print(f"describe: {rate:.1f} scans/s ({dim}-d descriptors, batch 32, {args.threads} threads)")
    print("| database | build s | queries/s (one at a time, k=5) | queries/s (batch 256) "
          "| descriptors MB | peak RSS growth MB |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for size, build_s, one, many, mb, rss in query_rates(args.sizes, args.dim):
        print(f"| {size:,} | {build_s:.2f} | {one:,.0f} | {many:,.0f} | {mb:.0f} | {rss:.0f} |")


if __name__ == "__main__":
    main()
