"""The cost of a distillation step against a plain one (MinkLoc3D by default, batch 64).

Usage: python benchmarks/distillation_step.py [--backbone minkloc3d] [--batch 64] [--threads 2]
       [--iters 5] [--precision fp32|bf16] [--profile]

Times one optimizer step of fine-tuning (student forward, triplet loss, backward, Adam step)
and of KDF (the same plus the frozen teacher's forward, L_RKD and L_DKD through the method's
``loss_terms`` hook), alternating the two so that drift hits both, and the parts of the extra:
the teacher forward alone and the two losses' forward+backward alone.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from backbones import load_clouds  # noqa: E402

from clpr.losses.distillation import distribution_kd_loss, ranking_kd_loss  # noqa: E402
from clpr.losses.triplet import TripletLoss  # noqa: E402
from clpr.methods.base import StepContext, build_method, freeze_as_teacher  # noqa: E402
from clpr.models.build import build_backbone  # noqa: E402


class _Batch:
    def __init__(self, clouds: torch.Tensor) -> None:
        b = len(clouds)
        self.clouds = clouds
        ids = torch.arange(b)
        self.positives = (ids[:, None] // 4 == ids[None] // 4) & ~torch.eye(b, dtype=torch.bool)
        self.negatives = ids[:, None] // 4 != ids[None] // 4
        self.from_memory = None


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--backbone", default="minkloc3d")
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--iters", type=int, default=5)
    parser.add_argument("--precision", default="fp32")
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    batch = _Batch(load_clouds(args.batch))
    model = build_backbone(args.backbone)
    if args.precision != "fp32":  # lazily: an older clpr tree (--against-style) has fp32 only
        from clpr.models.precision import resolve_precision, set_precision

        set_precision(model, resolve_precision(args.precision, torch.device("cpu")))
    teacher = freeze_as_teacher(copy.deepcopy(model))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)
    triplet = TripletLoss(0.2, True, "all")
    kdf = build_method("kdf", {})
    ctx = StepContext(1, ("b",), model, teacher, torch.device("cpu"), epochs=3)

    def step(distil: bool) -> None:
        out = model(batch.clouds)
        terms = {"place": triplet(out.embedding, batch.positives, batch.negatives)[0]}
        if distil:
            terms.update(kdf.loss_terms(batch, out, ctx))
        optimizer.zero_grad(set_to_none=True)
        sum(terms.values()).backward()
        optimizer.step()

    def teacher_forward() -> None:
        with torch.no_grad():
            teacher(batch.clouds)

    emb = model(batch.clouds).embedding.detach()
    with torch.no_grad():
        old = teacher(batch.clouds).embedding
    p = kdf.params

    def losses_only() -> None:  # the two terms on fixed embeddings, no teacher forward
        new = emb.clone().requires_grad_(True)
        rkd = ranking_kd_loss(new, old, p.tau, p.tau_scale, p.exclude_query)
        dkd = distribution_kd_loss(
            new, old, p.temperature, p.divergence, p.reduction, p.temperature_scale
        )
        (rkd + dkd).backward()

    for fn in (lambda: step(False), lambda: step(True)):
        fn()  # warm-up
    times = {"plain": 0.0, "kdf": 0.0, "teacher": 0.0, "losses": 0.0}
    for _ in range(args.iters):
        for name, fn in (
            ("plain", lambda: step(False)),
            ("kdf", lambda: step(True)),
            ("teacher", teacher_forward),
            ("losses", losses_only),
        ):
            start = time.perf_counter()
            fn()
            times[name] += (time.perf_counter() - start) / args.iters
    print(
        f"{args.backbone}, batch {args.batch}, {args.threads} threads, {args.precision}, "
        f"torch {torch.__version__}"
    )
    print("| what | s/step |\n|---|---|")
    print(f"| plain step (fine-tuning) | {times['plain']:.3f} |")
    print(f"| KDF step | {times['kdf']:.3f} |")
    print(
        f"| extra | {times['kdf'] - times['plain']:.3f} "
        f"(+{100 * (times['kdf'] / times['plain'] - 1):.0f} %) |"
    )
    print(f"| - teacher forward alone (no grad) | {times['teacher']:.3f} |")
    print(f"| - L_RKD + L_DKD forward+backward alone | {times['losses']:.3f} |")
    if args.profile:
        from torch.profiler import profile

        with profile() as prof:
            step(True)
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))


if __name__ == "__main__":
    main()
