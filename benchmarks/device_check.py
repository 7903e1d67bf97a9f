"""One prepared check of the GPU path, for a session that is lent a GPU (minutes, not hours).

Usage: python benchmarks/device_check.py [--device cuda] [--out DIR] [--quick]

1. the CUDA path is correct: MinkLoc3D and PointNetVLAD forward + backward on the same batch give
   the same embeddings and gradients on the device as on the CPU (tolerances printed);
2. speed: forward+backward and inference clouds/s of every backbone on batches of 16/64 real
   `small` scans (generated if absent);
3. a short continual run on the device (`tiny`, KDF, 2 steps) and its recall matrix;
writes ``device_check.json`` to --out. On a CPU (``--device cpu``) it is a smoke test of itself.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))


def compare(name: str, device: torch.device, clouds: torch.Tensor) -> dict:
    from clpr.models.build import build_backbone

    torch.manual_seed(0)
    cpu_model = build_backbone(name)
    dev_model = build_backbone(name).to(device)
    dev_model.load_state_dict(cpu_model.state_dict())
    out = {}
    for model, x, key in ((cpu_model, clouds, "cpu"), (dev_model, clouds.to(device), "dev")):
        e = model(x).embedding
        e.square().mean().backward()
        out[key] = (e.detach().cpu(), [p.grad.detach().cpu() for p in model.parameters()])
    (e_cpu, g_cpu), (e_dev, g_dev) = out["cpu"], out["dev"]
    grad_rel = max(
        ((a - b).norm() / a.norm().clamp_min(1e-12)).item() for a, b in zip(g_cpu, g_dev)
    )
    return {
        "embedding_max_abs_diff": (e_cpu - e_dev).abs().max().item(),
        "embedding_scale": e_cpu.abs().max().item(),
        "max_param_grad_rel_diff": grad_rel,
    }


def speed(name: str, device: torch.device, clouds: torch.Tensor, iters: int = 3) -> dict:
    from clpr.models.build import build_backbone

    model = build_backbone(name).to(device)
    x = clouds.to(device)

    def sync():
        if device.type == "cuda":
            torch.cuda.synchronize()

    model(x).embedding.square().mean().backward()
    sync()
    start = time.perf_counter()
    for _ in range(iters):
        model.zero_grad(set_to_none=True)
        model(x).embedding.square().mean().backward()
    sync()
    train = iters * len(x) / (time.perf_counter() - start)
    model.eval()
    with torch.no_grad():
        model(x)
        sync()
        start = time.perf_counter()
        for _ in range(iters):
            model(x)
        sync()
    infer = iters * len(x) / (time.perf_counter() - start)
    peak = torch.cuda.max_memory_allocated(device) / 2**20 if device.type == "cuda" else None
    return {"fwd_bwd_clouds_per_s": round(train, 1), "inference_clouds_per_s": round(infer, 1),
            "peak_gpu_mb": peak}  # fmt: skip


def short_run(device: str, out: Path) -> dict:
    root, prepared, run = out / "synth-tiny", out / "synth-tiny-prepared", out / "run"
    py = [sys.executable, "-m", "clpr.cli"]
    subprocess.run([*py, "synth", "--preset", "tiny", "--out", str(root)], check=True)
    subprocess.run([*py, "prepare", "synth", str(root), "--out", str(prepared)], check=True)
    start = time.perf_counter()
    subprocess.run([*py, "train", "--protocol", "synth-2step", "--prepared", str(prepared),
                    "--out", str(run), "method.name=kdf", "optim.epochs=2",
                    "optim.initial_epochs=2", f"device={device}"], check=True)  # fmt: skip
    matrix = json.loads((run / "recall_matrix.json").read_text())
    return {"seconds": round(time.perf_counter() - start, 1), "recall_at_1": matrix["recall_at_1"]}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--out", type=Path, default=Path("/tmp/clpr-device-check"))
    parser.add_argument("--quick", action="store_true", help="batch 16 only, no TransLoc3D")
    args = parser.parse_args()
    from backbones import load_clouds

    device = torch.device(args.device)
    args.out.mkdir(parents=True, exist_ok=True)
    report = {"device": str(device), "torch": torch.__version__}
    if device.type == "cuda":
        report["gpu"] = torch.cuda.get_device_name(device)
    small = load_clouds(8)
    report["equivalence"] = {n: compare(n, device, small) for n in ("minkloc3d", "pointnetvlad")}
    print(json.dumps(report["equivalence"], indent=1), flush=True)
    names = ["minkloc3d", "pointnetvlad", "logg3d"] + ([] if args.quick else ["transloc3d"])
    report["speed"] = {}
    for batch in (16,) if args.quick else (16, 64):
        clouds = load_clouds(batch)
        for name in names:
            report["speed"][f"{name}/b{batch}"] = speed(name, device, clouds)
            print(name, batch, report["speed"][f"{name}/b{batch}"], flush=True)
    report["short_run"] = short_run(args.device, args.out)
    (args.out / "device_check.json").write_text(json.dumps(report, indent=1))
    print(json.dumps(report["short_run"]))


if __name__ == "__main__":
    main()
