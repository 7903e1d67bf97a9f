"""Backs docs/methods.md, "Loss terms per backbone at the start of step 2": no faithful method's
loss term is almost always zero.

Size and firing rate of every method's loss terms in the first epoch of step 2, per backbone.

Usage: nice python experiments/loss_terms.py --backbones minkloc3d logg3d [--initial-epochs 10]
    [--methods finetune lwf ...] [--out runs/loss-terms]

Trains step 1 (urban, ``--initial-epochs``) once per backbone with the engine, then one epoch of
step 2 (campus) per method starting from it (``initial_from``), with the measured setting
(configs/synth-small-minkloc3d.yaml, memory 64 pairs). From each run's ``scalars.csv``: the mean
of each term over the epoch's batches, its size relative to the place loss, and the share of the
batches on which it was non-zero. A term under 1 % of the place loss, or rarely non-zero, is a
defect unless its paper intends it (docs/methods.md). Finished runs are reused.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import torch

from clpr import registry
from clpr.config import load_config
from clpr.engine.train import run_protocol
from clpr.protocol import load_protocol

HERE = Path(__file__).parent
PROTOCOL = HERE / "protocols" / "loss-terms-2step.yaml"
CONFIG = HERE.parent / "configs" / "synth-small-minkloc3d.yaml"
BACKBONE_PARAMS = {"minkloc3d": {"voxel_size": 0.02}}
CONTRASTIVE = {"ccl", "kdf-c"}


def run(out: Path, backbone: str, method: str, extra: list[str], prepared: Path) -> Path:
    folder = out / backbone / method
    if (folder / "metrics.json").is_file():
        return folder
    params = json.dumps(BACKBONE_PARAMS.get(backbone, {}))
    cfg = load_config(
        CONFIG,
        [f"backbone.name={backbone}", f"backbone.params={params}", f"method.name={method}"] + extra,
    )
    run_protocol(cfg, load_protocol(str(PROTOCOL)), prepared, folder, force=True, progress=True)
    return folder


def step2_row(folder: Path) -> dict:
    with (folder / "scalars.csv").open(newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["step"] == "2"]
    row = rows[0]
    return {
        "terms": json.loads(row["terms"]),
        "nonzero": json.loads(row.get("terms_nonzero") or "{}"),
        "seconds": float(row["seconds"]),
        "batch_size": int(row["batch_size"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backbones", nargs="+", default=["minkloc3d", "logg3d"])
    parser.add_argument("--methods", nargs="+", default=None)
    parser.add_argument("--initial-epochs", type=int, default=10)
    parser.add_argument("--prepared", type=Path, default=Path("data/synth-small-prepared"))
    parser.add_argument("--out", type=Path, default=Path("runs/loss-terms"))
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("overrides", nargs="*", help="extra key=value for every run")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    methods = args.methods or [m for m in registry.names("methods") if m != "joint"]
    schedule = [
        f"optim.initial_epochs={args.initial_epochs}",
        f"optim.initial_milestones=[{args.initial_epochs}]",
        "optim.epochs=1",
        "optim.milestones=[1]",
    ] + args.overrides
    results = []
    for backbone in args.backbones:
        first = {}
        for method in methods:
            kind = "contrastive" if method in CONTRASTIVE or method == "micl-c" else "triplet"
            extra = list(schedule)
            if kind in first:
                extra.append(f"initial_from={first[kind]}")
            folder = run(args.out, backbone, method, extra, args.prepared)
            first.setdefault(kind, folder)
            results.append({"backbone": backbone, "method": method, **step2_row(folder)})
    store = args.out / "loss_terms.json"  # merged with earlier invocations (other backbones)
    earlier = json.loads(store.read_text()) if store.is_file() else []
    mine = {(r["backbone"], r["method"]) for r in results}
    merged = [r for r in earlier if (r["backbone"], r["method"]) not in mine] + results
    store.write_text(json.dumps(merged, indent=1))
    print("| backbone | method | term | mean, epoch 1 of step 2 | % of place | non-zero batches |")
    print("|---|---|---|---|---|---|")
    for r in results:
        place = r["terms"].get("place", float("nan"))
        for term, value in r["terms"].items():
            share = r["nonzero"].get(term)
            fired = f"{100 * share:.0f} %" if share is not None else "n/a"
            print(
                f"| {r['backbone']} | {r['method']} | {term} | {value:.3g} | "
                f"{100 * value / place:.1f} | {fired} |"
            )


if __name__ == "__main__":
    main()
