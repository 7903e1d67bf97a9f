"""Cost of the coordinate work of a sparse backbone: the kernel maps a forward pass builds.

Usage: python benchmarks/kernel_maps.py [--threads 1] [--batch 16 64] [--repeats 5]
           [--backbone minkloc3d] [--voxel-size 0.02] [--against OLD_SOURCE_TREE]
           [--allocator tuned|default|both]

Per batch size: seconds to quantise a batch of real synthetic scans and build every kernel map
one forward of the backbone asks for (timed apart from the convolutions by recording which maps
the forward asked for, then building them again on a fresh context), and the seconds of the
whole forward + backward. ``--against`` runs another clpr source tree (``git worktree add
/tmp/old REV``) in interleaved subprocesses, and checks that both build the same maps.
``--allocator``: glibc as the CLI sets it (``clpr/allocator.py``), as it comes, or both.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _requests(model, clouds):
    """The (kind, stride, kernel) maps one forward builds, in order."""
    from clpr.models.sparse import coords as sc

    asked = []
    names = ["neighbour_table", "kernel_map", "strided_map", "transposed_map"]
    originals = {  # an older tree may lack some of them
        name: getattr(sc.CoordinateContext, name)
        for name in names
        if hasattr(sc.CoordinateContext, name)
    }

    def spy(name):
        def wrapped(self, stride, *rest):
            asked.append((name, stride, *rest))
            return originals[name](self, stride, *rest)

        return wrapped

    for name in originals:
        setattr(sc.CoordinateContext, name, spy(name))
    try:
        with torch.no_grad():
            model(clouds)
    finally:
        for name, fn in originals.items():
            setattr(sc.CoordinateContext, name, fn)
    return list(dict.fromkeys(asked))


def _build(clouds, voxel_size, asked):
    from clpr.models.sparse.coords import _quantize

    ctx = _quantize(clouds, voxel_size).tensor.ctx
    maps = []
    for name, stride, *rest in asked:
        maps.append(getattr(ctx, name)(stride, *rest))
    return maps


def _digest(maps) -> str:
    """One hash of every map's pairs (the same maps give the same digest)."""
    h = hashlib.sha256()
    for kmap in maps:
        h.update(str(kmap.num_out).encode())
        for pair in kmap.pairs:
            for idx in pair:
                h.update(b"-" if idx is None else idx.numpy().tobytes())
    return h.hexdigest()[:16]


def run_one(backbone: str, voxel_size: float, batch: int, repeats: int) -> dict:
    from backbones import load_clouds

    from clpr.models.build import build_backbone

    torch.manual_seed(0)
    clouds = load_clouds(batch)
    model = build_backbone(backbone, voxel_size=voxel_size)
    asked = _requests(model, clouds)
    _build(clouds, voxel_size, asked)  # warm-up
    # the digest covers every map as pairs (a neighbour table as the kernel map made from it),
    # so trees that build a stem's map differently still compare
    as_pairs = [("kernel_map", *a[1:]) if a[0] == "neighbour_table" else a for a in asked]
    maps = _build(clouds, voxel_size, list(dict.fromkeys(as_pairs)))
    start = time.perf_counter()
    for _ in range(repeats):
        _build(clouds, voxel_size, asked)
    maps_s = (time.perf_counter() - start) / repeats

    def step():
        model.zero_grad(set_to_none=True)
        model(clouds.clone()).embedding.square().mean().backward()  # clone: no reused coords

    step()
    start = time.perf_counter()
    for _ in range(repeats):
        step()
    step_s = (time.perf_counter() - start) / repeats
    return {
        "batch": batch, "maps": len(asked), "maps_s": maps_s, "step_s": step_s,
        "digest": _digest(maps), "asked": [list(map(str, a)) for a in asked],
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--batch", type=int, nargs="*", default=[16, 64])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--backbone", default="minkloc3d")
    parser.add_argument("--voxel-size", type=float, default=0.02)
    parser.add_argument("--against", default=None, help="another clpr source tree")
    parser.add_argument("--allocator", choices=["tuned", "default", "both"], default="tuned")
    parser.add_argument("--only", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.only is not None:
        if args.allocator == "tuned":
            try:
                from clpr import allocator
            except ImportError:  # an older tree: the allocator as it comes
                pass
            else:
                allocator.tune()
        result = run_one(args.backbone, args.voxel_size, args.only, args.repeats)
        print(json.dumps(result))
        return
    here = str(Path(__file__).resolve().parents[1])
    trees = ([("before", args.against)] if args.against else []) + [("now", here)]
    kinds = ["default", "tuned"] if args.allocator == "both" else [args.allocator]
    variants = [(label, source, kind) for label, source in trees for kind in kinds]
    rows = []
    for batch in args.batch:
        for label, source, kind in variants:
            cmd = [
                sys.executable, __file__, "--only", str(batch), "--threads", str(args.threads),
                "--repeats", str(args.repeats), "--backbone", args.backbone,
                "--voxel-size", str(args.voxel_size), "--allocator", kind,
            ]  # fmt: skip
            env = {**os.environ, "PYTHONPATH": source}
            out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
            code = f"{label}, {kind} allocator" if len(kinds) > 1 else label
            rows.append({**json.loads(out.strip().splitlines()[-1]), "code": code})
    print(
        f"\n{args.backbone}, voxel {args.voxel_size}, {args.threads} thread(s), "
        f"torch {torch.__version__}; maps asked by one forward: {rows[0]['asked']}\n"
    )
    print("| batch | code | kernel maps s | fwd+bwd s | maps share | maps digest |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['batch']} | {r['code']} | {r['maps_s']:.3f} | {r['step_s']:.3f} | "
            f"{100 * r['maps_s'] / r['step_s']:.0f} % | {r['digest']} |"
        )
    if args.against:
        same = all(len({r["digest"] for r in rows if r["batch"] == b}) == 1 for b in args.batch)
        print(f"\nsame maps before and now: {same}")


if __name__ == "__main__":
    main()
