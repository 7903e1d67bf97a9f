"""Backs docs/benchmarks.md, "Rows with and without fusion train the same model": twins end with
bit-identical weights.

Do rows that differ only in knowledge fusion train the same model? Fusion changes KDF's
retrieval descriptor (old ⊕ new), not its training, so a Table V row with fusion and its twin
without should end every step with the same weights; then a fused row needs only the evaluation
of its twin's step checkpoints, not a training run of its own.

Usage: python experiments/fusion_twins.py [--runs runs/sweeps] [--seeds 0 1 2]
           [--pair A=B ...]

A pair names two row folders under ``--runs`` (``SWEEP/BACKBONE/ROW``); the default pairs are
the demo Table V's (``table5-seeds-synth``, its KDF row being Table II's). For each pair, seed
and step: whether the model weights of the step checkpoints are bit-identical, and the largest
absolute difference of a weight.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

DEMO_TABLE5 = "table5-seeds-synth/minkloc3d"
DEFAULT_PAIRS = [
    f"{DEMO_TABLE5}/base={DEMO_TABLE5}/base---fusion",
    f"{DEMO_TABLE5}/base---rkd={DEMO_TABLE5}/base---rkd---fusion",
    f"{DEMO_TABLE5}/base---dkd={DEMO_TABLE5}/base---dkd---fusion",
    f"{DEMO_TABLE5}/base---rkd---dkd=table2-seeds-synth/minkloc3d/kdf",
]


def step_weights(run: Path) -> dict[int, dict[str, torch.Tensor]]:
    """Each step checkpoint's model weights, by step."""
    out = {}
    for path in sorted((run / "checkpoints").glob("step_*.pt")):
        step = int(path.stem.split("_")[1])
        out[step] = torch.load(path, map_location="cpu", weights_only=False)["model"]
    if not out:
        raise SystemExit(f"{run}: no step checkpoints")
    return out


def compare(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> tuple[bool, float]:
    if a.keys() != b.keys():
        return False, float("inf")
    same = all(torch.equal(a[k], b[k]) for k in a)
    floats = [k for k in a if a[k].is_floating_point()]
    diff = max(((a[k] - b[k]).abs().max().item() for k in floats), default=0.0)
    return same, diff


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=Path, default=Path("runs/sweeps"))
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--pair", action="append", default=None, help="ROW_A=ROW_B")
    args = parser.parse_args()
    print("| row | twin | seed | step | identical | max abs diff |")
    print("|---|---|---|---|---|---|")
    identical = total = 0
    for pair in args.pair or DEFAULT_PAIRS:
        left, right = pair.split("=")
        for seed in args.seeds:
            a = step_weights(args.runs / left / f"seed{seed}")
            b = step_weights(args.runs / right / f"seed{seed}")
            for step in sorted(a.keys() & b.keys()):
                same, diff = compare(a[step], b[step])
                identical, total = identical + same, total + 1
                print(f"| {left} | {right} | {seed} | {step} | {same} | {diff:.3g} |")
    print(f"\n{identical} of {total} step checkpoints bit-identical")


if __name__ == "__main__":
    main()
