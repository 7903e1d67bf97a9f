"""Place recognition speed: scans/s to describe, and faiss queries/s against databases of 10k,
100k and 1M descriptors (synthetic descriptors for the large ones), with memory; exact search
and, with ``--search exact hnsw``, the approximate HNSW index with its Recall@1 against exact.

Usage: python benchmarks/place_speed.py [--dim 256] [--threads 2] [--run RUN_DIR]
       [--sizes 10000 100000] [--search exact hnsw] [--ef-search 16 64 256]

Synthetic descriptors: unit vectors lifted from a 16-d (``--latent``) Gaussian latent (real place
descriptors lie near a low-dimensional manifold; i.i.d. 256-d noise would be a worst case no map
looks like).
Queries are fresh samples of the same distribution, not database rows.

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


def synthetic_descriptors(rng, n: int, lift: np.ndarray) -> np.ndarray:
    x = rng.standard_normal((n, lift.shape[0]), dtype=np.float32) @ lift
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def _timed_queries(db, queries, batch: int) -> tuple[float, float, np.ndarray]:
    db.search(queries[:1], 1)
    start, single = time.perf_counter(), 0
    while time.perf_counter() - start < 2.0:  # one query at a time (a robot's loop)
        db.search(queries[single % batch : single % batch + 1], 5)
        single += 1
    one_qps = single / (time.perf_counter() - start)
    start = time.perf_counter()
    _, idx = db.search(queries, 5)
    return one_qps, batch / (time.perf_counter() - start), idx


def query_rates(
    sizes, dim: int, search: str, latent: int, efs: list[int], batch: int = 256
) -> list[tuple]:
    from clpr.place import PlaceDatabase

    rng = np.random.default_rng(0)
    lift = rng.standard_normal((latent, dim), dtype=np.float32)
    rows = []
    for size in sizes:
        descriptors = synthetic_descriptors(rng, size, lift)
        queries = synthetic_descriptors(rng, batch, lift)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        start = time.perf_counter()
        db = PlaceDatabase(descriptors, search=search)
        build_s = time.perf_counter() - start
        truth = None if search == "exact" else PlaceDatabase(descriptors).search(queries, 1)[1]
        for ef in [None] if search == "exact" else efs:
            if ef is not None:
                db.ef_search = ef
            one_qps, batch_qps, idx = _timed_queries(db, queries, batch)
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            recall = 1.0 if truth is None else float((idx[:, 0] == truth[:, 0]).mean())
            mb, rss = descriptors.nbytes / 2**20, (peak - before) / 1024
            rows.append((search, ef, size, build_s, one_qps, batch_qps, recall, mb, rss))
        del db, descriptors
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--dim", type=int, default=256)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--run", type=Path, default=None)
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--search", nargs="*", default=["exact"], choices=["exact", "hnsw"])
    parser.add_argument("--latent", type=int, default=16, help="intrinsic dimension")
    parser.add_argument("--ef-search", type=int, nargs="*", default=[64], help="hnsw beams")
    parser.add_argument("--no-describe", action="store_true", help="only the database part")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    import faiss

    faiss.omp_set_num_threads(args.threads)
    if not args.no_describe:
        rate, dim = describe_rate(args.run)
        print(f"describe: {rate:.1f} scans/s ({dim}-d, batch 32, {args.threads} threads)")
    print("| search | efSearch | database | build s | queries/s (one at a time, k=5) "
          "| queries/s (batch 256) | R@1 vs exact | descriptors MB "
          "| peak RSS growth MB |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for search in args.search:
        for kind, ef, size, build_s, one, many, recall, mb, rss in query_rates(
            args.sizes, args.dim, search, args.latent, args.ef_search
        ):
            print(f"| {kind} | {ef or '-'} | {size:,} | {build_s:.2f} | {one:,.0f} | {many:,.0f} "
                  f"| {recall:.3f} | {mb:.0f} | {rss:.0f} |")  # fmt: skip


if __name__ == "__main__":
    main()
