"""Backbone speed on CPU: batches of 16 x 4096-point clouds from the synthetic benchmark.

Usage: python benchmarks/backbones.py [--threads 2] [--iters 3] [--profile]
           [--precision fp32 bf16] [--against OLD_SOURCE_TREE]
Each (backbone, precision, source) runs in its own subprocess so that peak memory (max RSS) is its
own. Reports forward+backward and inference clouds/s; for PointNetVLAD the achieved GFLOP/s (FLOPs
counted by torch.utils.flop_counter) against this machine's fp32 matmul peak measured in the same
run. ``--against`` also measures another clpr source tree (e.g. ``git worktree add /tmp/old REV``)
in fp32, interleaved with this one, for a before/after table from one run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import torch

BACKBONES = ["pointnetvlad", "minkloc3d", "minkloc3dv2", "logg3d", "transloc3d"]


def load_clouds(n: int = 16) -> torch.Tensor:
    """Real synthetic scans (urban, campus, riverside, suburb test scans), generated if absent."""
    from clpr.data import pointnetvlad as pnv
    from clpr.data.layout import read_layout

    root = Path("data/synth-small")
    if not (root / "benchmark.json").is_file():
        subprocess.run(
            [sys.executable, "-m", "clpr.cli", "synth", "--preset", "small", "--out", str(root)],
            check=True,
        )
    paths = []
    for env in ("urban", "campus", "riverside", "suburb"):
        layout = read_layout(root / env)
        run = pnv.list_run(root, env, layout.test_runs[0], layout.test_folder, layout.test_csv)
        paths += run.rel_paths[: n // 4]
    return torch.from_numpy(pnv.read_clouds(root, paths))


def matmul_peak_gflops(size: int = 2048, iters: int = 10) -> float:
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    start = time.perf_counter()
    for _ in range(iters):
        a @ b
    return 2 * size**3 * iters / (time.perf_counter() - start) / 1e9


def run_one(name: str, iters: int, profile: bool, precision: str = "fp32") -> dict:
    from clpr.models.build import build_backbone, count_parameters

    torch.manual_seed(0)
    clouds = load_clouds()
    model = build_backbone(name)
    if precision != "fp32":  # an older tree without clpr.models.precision measures fp32 only
        from clpr.models.precision import resolve_precision, set_precision

        set_precision(model, resolve_precision(precision, torch.device("cpu")))
    result = {"backbone": name, "params": count_parameters(model), "precision": precision}

    def train_step():
        model.zero_grad(set_to_none=True)
        model(clouds).embedding.square().mean().backward()

    train_step()  # warm-up: allocator, kernel maps code paths
    start = time.perf_counter()
    for _ in range(iters):
        train_step()
    result["train_s_per_batch"] = (time.perf_counter() - start) / iters
    model.eval()
    with torch.no_grad():
        model(clouds)
        start = time.perf_counter()
        for _ in range(iters):
            model(clouds)
        result["infer_s_per_batch"] = (time.perf_counter() - start) / iters
    model.train()
    if name == "pointnetvlad":
        from torch.utils.flop_counter import FlopCounterMode

        with FlopCounterMode(display=False) as counter:
            train_step()
        result["train_gflop_per_batch"] = counter.get_total_flops() / 1e9
        result["matmul_peak_gflops"] = matmul_peak_gflops()
    if profile:
        from torch.profiler import profile as torch_profile

        with torch_profile() as prof:
            train_step()
        top = prof.key_averages()
        ops = sorted(
            (
                e
                for e in top
                if not e.key.startswith(
                    ("autograd::", "_GatherMatmul", "aten::matmul", "aten::linear")
                )
            ),
            key=lambda e: e.self_cpu_time_total,
            reverse=True,
        )[:4]
        total = sum(e.self_cpu_time_total for e in top)
        result["hottest_ops"] = [
            (e.key, round(100 * e.self_cpu_time_total / total, 1)) for e in ops
        ]
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return result


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--iters", type=int, default=3)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--only", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--backbones", nargs="*", default=BACKBONES)
    parser.add_argument("--precision", nargs="*", default=["fp32"], choices=["fp32", "bf16"])
    parser.add_argument("--against", default=None, help="another clpr source tree (fp32)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.only:
        print(json.dumps(run_one(args.only, args.iters, args.profile, args.precision[0])))
        return
    load_clouds()  # generate the data once, outside the timed subprocesses
    here = str(Path(__file__).resolve().parents[1])
    variants = ([("before", args.against, "fp32")] if args.against else []) + [
        ("now", here, p) for p in args.precision
    ]
    rows = []
    for name in args.backbones:
        for label, source, precision in variants:
            cmd = [
                sys.executable, __file__, "--only", name, "--threads", str(args.threads),
                "--iters", str(args.iters), "--precision", precision,
            ] + (["--profile"] if args.profile else [])  # fmt: skip
            env = {**os.environ, "PYTHONPATH": source}
            out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
            rows.append({**json.loads(out.strip().splitlines()[-1]), "source": label})
            print(json.dumps(rows[-1]), file=sys.stderr)
    print(f"\nbatch 16 x 4096 points, {args.threads} threads, torch {torch.__version__}\n")
    print(
        "| backbone | code | precision | fwd+bwd s/batch | fwd+bwd clouds/s | speed-up "
        "| inference clouds/s | peak RSS (MB) |\n|---|---|---|---|---|---|---|---|"
    )
    first = {}
    for r in rows:
        base = first.setdefault(r["backbone"], r["train_s_per_batch"])
        print(
            f"| {r['backbone']} | {r['source']} | {r['precision']} | "
            f"{r['train_s_per_batch']:.2f} | {16 / r['train_s_per_batch']:.1f} | "
            f"{base / r['train_s_per_batch']:.2f}x | {16 / r['infer_s_per_batch']:.1f} | "
            f"{r['peak_rss_mb']:.0f} |"
        )
    for r in rows:
        if "train_gflop_per_batch" in r:
            achieved = r["train_gflop_per_batch"] / r["train_s_per_batch"]
            print(
                f"\nPointNetVLAD: {r['train_gflop_per_batch']:.1f} GFLOP per fwd+bwd batch, "
                f"{achieved:.1f} GFLOP/s achieved vs fp32 matmul peak "
                f"{r['matmul_peak_gflops']:.1f} GFLOP/s = "
                f"{100 * achieved / r['matmul_peak_gflops']:.0f} %"
            )
        if "hottest_ops" in r:
            print(
                f"\n{r['backbone']} ({r['source']}, {r['precision']}) hottest ops (self CPU %): "
                f"{r['hottest_ops']}"
            )


if __name__ == "__main__":
    main()
