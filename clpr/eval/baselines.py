"""Training-free baselines over a prepared folder (reads artifacts and scans)."""

from __future__ import annotations

import zlib
from pathlib import Path

from clpr.data.artifacts import environment_root, load_eval_set, read_index
from clpr.errors import ClprError
from clpr.eval.handcrafted import random_descriptors, ring_height
from clpr.eval.runner import EnvironmentResult, evaluate_environment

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
    prepared: Path, descriptor: str, root: Path | None = None
) -> list[EnvironmentResult]:
    describe = get_descriptor(descriptor)
    index = read_index(prepared)
    results = []
    for env, entry in index["environments"].items():
        if "eval" not in entry:  # a training-only environment (In-house)
            continue
        env_root = Path(root) if root else environment_root(index, env)
        es = load_eval_set(Path(prepared) / entry["eval"], env_root)
        results.append(evaluate_environment(es, env_root, describe, batch=16))
    return results
