"""What ``clpr.engine.plan`` needs from disk and from this machine: each environment's sizes
from the prepared folder (training scans from its index, evaluated clouds and distinct queries
from its evaluation sets) and a cost per cloud measured on a few scans of every trained
environment."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from clpr.config import RunConfig, resolve_device
from clpr.data import pointnetvlad as pnv
from clpr.data.artifacts import environment_root, load_eval_set, load_training_set, read_index
from clpr.engine.plan import Costs, EnvironmentSizes, measure_costs
from clpr.eval.queries import distinct_queries
from clpr.models.build import build_backbone
from clpr.models.precision import resolve_precision, set_precision
from clpr.protocol import Protocol, check_prepared

PROBE_CLOUDS = 32


def environment_sizes(protocol: Protocol, prepared: Path) -> dict[str, EnvironmentSizes]:
    check_prepared(protocol, prepared)
    index = read_index(prepared)
    entries, trained = index["environments"], set(protocol.trained_environments())
    out = {}
    for name, entry in protocol.environments.items():
        scans = int(entries[name].get("train_scans", 0)) if name in trained else 0
        sets = [load_eval_set(prepared / entries[s]["eval"]) for s in entry.sets(name)]
        out[name] = EnvironmentSizes(
            scans, sum(len(r) for s in sets for r in s.runs), sum(map(distinct_queries, sets))
        )
    return out


def probe_costs(cfg: RunConfig, protocol: Protocol, prepared: Path) -> Costs:
    """One backbone of the config on ``PROBE_CLOUDS`` training scans, as many from each trained
    environment (a sparse backbone's cost follows the occupied voxels, which differ by
    environment: the regime's riverside epochs take 2-3x its suburb's)."""
    index = read_index(prepared)
    envs = list(dict.fromkeys(protocol.trained_environments()))
    each = max(PROBE_CLOUDS // len(envs), 2)
    parts = []
    for env in envs:
        root = environment_root(index, env)
        ts = load_training_set(prepared / index["environments"][env]["train"], root)
        parts.append(pnv.read_clouds(root, ts.rel_paths[:: max(len(ts) // each, 1)][:each]))
    clouds = torch.from_numpy(np.concatenate(parts))
    device = resolve_device(cfg.device)
    torch.manual_seed(cfg.seed)
    model = build_backbone(cfg.backbone.name, **cfg.backbone.params).to(device)
    set_precision(model, resolve_precision(cfg.precision, device))
    return measure_costs(model, clouds.to(device))
