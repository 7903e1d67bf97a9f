"""Backs docs/methods.md, "Loss terms per backbone at the start of step 2": KDF's and LwF's
distillation terms under the old and new definitions (their scale against the place loss).

KDF's and LwF's distillation terms under the old and the new definitions, on one trained pair.

Usage: python experiments/distillation_scale.py runs/loss-terms/<backbone>/kdf [--batches 4]

Takes a run of experiments/loss_terms.py: its step-1 model is the teacher, its model after one
epoch of step 2 the student (the start of step 2). On a few campus training batches (16 clouds,
pairs, no augmentation) it prints the place loss and each term as clpr computes it now and as it
did before the faithful-methods fixes (raw temperatures, KL + KL without the 1/2, soft ranks
without j = q, absolute tau), with the embedding statistics that explain the difference.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from clpr.config import RunConfig
from clpr.data.artifacts import environment_root, load_training_set, read_index
from clpr.losses.distillation import distance_scale, distribution_kd_loss, ranking_kd_loss
from clpr.losses.triplet import TripletLoss
from clpr.methods.lwf import lwf_loss
from clpr.models.build import build_backbone
from clpr.run import RunFolder
from clpr.training.batches import PairBatchSampler, load_training_clouds, make_batch


def _model(cfg: RunConfig, state: dict) -> torch.nn.Module:
    model = build_backbone(cfg.backbone.name, **cfg.backbone.params)
    model.load_state_dict(state)
    return model.eval()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--batches", type=int, default=4)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cfg, _ = RunFolder(args.run).definition()
    step2 = torch.load(
        args.run / "checkpoints" / "step_2.pt", map_location="cpu", weights_only=False
    )
    teacher, student = _model(cfg, step2["teacher"]), _model(cfg, step2["model"])
    prepared = Path(cfg.prepared)
    index = read_index(prepared)
    root = environment_root(index, "campus")
    ts = load_training_set(prepared / index["environments"]["campus"]["train"], root)
    clouds = load_training_clouds(ts, root)
    batches = PairBatchSampler(ts, 16, np.random.default_rng(0)).epoch()[: args.batches]
    loss = TripletLoss(cfg.loss.margin, cfg.loss.swap, cfg.loss.mining)
    rows: dict[str, list[float]] = {}
    stats: dict[str, list[float]] = {}

    def add(name, value):
        rows.setdefault(name, []).append(float(value))

    with torch.no_grad():
        for ids in batches:
            batch = make_batch(ts, clouds, ids)
            old, new = teacher(batch.clouds).embedding, student(batch.clouds).embedding
            stats.setdefault("norm", []).append(float(old.norm(dim=1).mean()))
            stats.setdefault("spread", []).append(float(old.std(dim=1).mean()))
            stats.setdefault("distance", []).append(float(distance_scale(old)))
            add("place (triplet)", loss(new, batch.positives, batch.negatives)[0])
            add("DKD now: 1/2 SKL, T 2 x spread, mean", distribution_kd_loss(new, old, 2.0))
            raw = distribution_kd_loss(new, old, 2.0, scale="none")
            add("DKD before: KL + KL, raw T 2, mean", 2 * raw)
            add(
                "DKD with the paper's sum (now, x batch)",
                distribution_kd_loss(new, old, 2.0, reduction="sum"),
            )
            add("LwF now: T 2 x spread", lwf_loss(new, old, 2.0, "embedding"))
            add("LwF before: raw T 2", lwf_loss(new, old, 2.0, "none"))
            add("RKD now: j = q, tau 0.1 x distance", ranking_kd_loss(new, old, 0.1, "distance"))
            add("RKD before: j != q, raw tau 0.1", ranking_kd_loss(new, old, 0.1, "none", True))
    place = np.mean(rows["place (triplet)"])
    name = cfg.backbone.name
    print(
        f"{name}: teacher embedding norm {np.mean(stats['norm']):.3g}, spread over dimensions "
        f"{np.mean(stats['spread']):.3g}, mean pairwise distance {np.mean(stats['distance']):.3g}"
    )
    print(f"| {name}: term | mean over {len(batches)} batches | % of place |")
    print("|---|---|---|")
    for term, values in rows.items():
        print(f"| {term} | {np.mean(values):.3g} | {100 * np.mean(values) / place:.2f} |")


if __name__ == "__main__":
    main()
