"""Training-free baselines over a prepared folder (reads artifacts and scans)."""

from __future__ import annotations

import zlib
from pathlib import Path

from clpr.data.artifacts import environment_root, load_eval_set, read_index
from clpr.errors import ClprError
from clpr.eval.benchmark_runner import Described, benchmark_results
from clpr.eval.handcrafted import random_descriptors, ring_height
from clpr.eval.runner import EnvironmentResult, describe_runs, score_environment

DESCRIPTORS = {
    "ring_height": ring_height,
    # Seeded by the batch's bytes (crc32, stable across processes) so reruns agree.
    "random": lambda clouds: random_descriptors(len(clouds), seed=zlib.crc32(clouds.tobytes())),
}


def untrained_network(backbone: str, seed: int = 0, batch: int = 16):
    """Descriptors of a randomly initialised backbone (eval mode): the floor a trained model
    must clear, next to chance and the handcrafted descriptor."""
    import torch

    from clpr.models.build import build_backbone

    torch.manual_seed(seed)
    model = build_backbone(backbone).eval()

    def describe(clouds):
        with torch.no_grad():
            return model(torch.from_numpy(clouds)).embedding.numpy()

    return describe


def get_descriptor(name: str):
    if name.startswith("untrained:"):
        from clpr import registry

        backbone = name.split(":", 1)[1]
        registry.get("backbones", backbone)  # a clear error for an unknown name
        return untrained_network(backbone)
    if name not in DESCRIPTORS:
        raise ClprError(
            f"unknown descriptor '{name}'; valid: {', '.join(DESCRIPTORS)}, untrained:<backbone>"
        )
    return DESCRIPTORS[name]


def evaluate_baseline(
    prepared: Path, descriptor: str, root: Path | None = None, benchmarks: list | None = None
) -> list[EnvironmentResult]:
    """Every evaluable environment's recall with a training-free descriptor; given a list,
    ``benchmarks`` receives the environments' own benchmarks' results (Wild-Places, HeLiPR)
    from the same descriptors, a floor to set beside their published baselines."""
    describe = get_descriptor(descriptor)
    index = read_index(prepared)
    results, described = [], []
    for env, entry in index["environments"].items():
        if "eval" not in entry:  # a training-only environment (In-house)
            continue
        env_root = Path(root) if root else environment_root(index, env)
        es = load_eval_set(Path(prepared) / entry["eval"], env_root)
        embeddings = describe_runs(es, env_root, describe, batch=16)
        results.append(score_environment(es, embeddings))
        if entry.get("benchmark"):
            described.append(Described(env, entry, es, env_root, embeddings))
    if benchmarks is not None:
        benchmarks.extend(benchmark_results(described))
    return results
