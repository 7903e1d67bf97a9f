"""What the cluster path costs: the same tiny sweep (a leader and a cell sharing its step 1) run
by the local pool and through a Ray cluster, seconds per cell.

    ray get-auth-token --generate && ray start --head --num-cpus 1   # one cell at a time
    python benchmarks/sweep_executors.py --prepared data/synth-tiny-prepared
    ray stop
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import yaml

from clpr import machine
from clpr.results.spec import load_sweep
from clpr.sweep.runner import run_sweep

ROOT = Path(__file__).resolve().parents[1]
SPEC = {
    "name": "executors",
    "protocol": str(ROOT / "tests/protocols/tiny-2step.yaml"),
    "overrides": [
        "optim.epochs=1",
        "batch.initial=8",
        "memory.pairs=8",
        "eval.batch=64",
        "backbone.params.voxel_size=0.03",
    ],
    "methods": [{"name": "finetune"}, {"name": "kdf"}],
    "backbones": [{"name": "minkloc3d"}],
    "seeds": [0],
    "resources": {"cpus": 1},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prepared", type=Path, required=True)
    parser.add_argument("--ray-address", default="auto")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep.yaml"
        path.write_text(yaml.safe_dump({**SPEC, "prepared": str(args.prepared)}))
        spec = load_sweep(path)
        seconds = {}
        for executor in ("local", "ray"):
            start = time.perf_counter()
            run_sweep(spec, Path(tmp) / executor, jobs=1, echo=lambda m: None, threads=1,
                      report=False, executor=executor, ray_address=args.ray_address)  # fmt: skip
            seconds[executor] = time.perf_counter() - start
    cells = 2
    for executor, total in seconds.items():
        print(f"{executor}: {total:.1f} s for {cells} cells, {total / cells:.1f} s per cell")
    print(f"overhead of Ray: {(seconds['ray'] - seconds['local']) / cells:+.1f} s per cell")
    print(f"machine: {machine.cpu_model()}, flags {' '.join(machine.cpu_flags())}")


if __name__ == "__main__":
    main()
