"""What one training cloud and one evaluated cloud cost MinkLoc3D on the regime's scans, by
voxel size, batch size and precision: the levers of a table's cost (docs/benchmarks.md).

Usage: python benchmarks/regime_step_cost.py [--prepared data/synth-regime-prepared]
           [--voxels 0.02 0.03 0.04] [--batches 32 64] [--precision fp32 bf16]
           [--threads 1] [--iters 3]

A training step is the backbone's forward, a batch-all triplet loss over the batch's own
positives and negatives, backward and Adam, as the engine's; an evaluated cloud is a forward in
eval mode. The clouds are the step's own training scans (campus). Also printed: the occupied
voxels per cloud (what MinkLoc3D's sparse convolutions scale with).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from clpr.engine.environments import load_environments
from clpr.engine.plan import measure_costs
from clpr.losses.triplet import TripletLoss
from clpr.models.build import build_backbone
from clpr.models.precision import resolve_precision, set_precision
from clpr.protocol import load_protocol
from clpr.training.batches import PairBatchSampler, masks


def occupied_voxels(clouds: torch.Tensor, voxel: float) -> float:
    keys = torch.floor(clouds / voxel).long()
    return float(np.mean([len(torch.unique(k, dim=0)) for k in keys]))


def measure(clouds, positives, negatives, voxel: float, precision: str, iters: int) -> dict:
    """The plan's own probe (``clpr.engine.plan.measure_costs``) with the engine's loss."""
    torch.manual_seed(0)
    model = build_backbone("minkloc3d", voxel_size=voxel)
    set_precision(model, resolve_precision(precision, torch.device("cpu")))
    triplet = TripletLoss(0.2, True, "all")
    costs = measure_costs(model, clouds, iters, loss=lambda e: triplet(e, positives, negatives)[0])
    return {"train_ms_per_cloud": round(1e3 * costs.train_s, 2),
            "eval_ms_per_cloud": round(1e3 * costs.eval_s, 2)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--prepared", type=Path, default=Path("data/synth-regime-prepared"))
    parser.add_argument("--environment", default="campus")
    parser.add_argument("--voxels", type=float, nargs="*", default=[0.02, 0.03, 0.04])
    parser.add_argument("--batches", type=int, nargs="*", default=[32, 64])
    parser.add_argument("--precision", nargs="*", default=["fp32"], choices=["fp32", "bf16"])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--iters", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    env = load_environments(load_protocol("synth-4step"), args.prepared)[args.environment]
    rows = []
    for batch in args.batches:
        sampler = PairBatchSampler(env.train, batch, np.random.default_rng(0), len(env.train))
        ids = np.asarray(sampler.epoch()[0])  # pairs of positives, as training draws them
        clouds = torch.from_numpy(env.clouds[ids]).float()
        positives, negatives = masks(env.train, ids)
        for voxel in args.voxels:
            for precision in args.precision:
                row = {"batch": batch, "voxel": voxel, "precision": precision,
                       "voxels_per_cloud": round(occupied_voxels(clouds, voxel)),
                       **measure(clouds, positives, negatives, voxel, precision, args.iters)}
                rows.append(row)
                print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
