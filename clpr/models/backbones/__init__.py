"""Backbones, one file each; each registers a Params dataclass whose ``build()`` makes the model.
Every model maps clouds (B, N, 3) in [-1, 1] to ``ModelOutput(embedding=(B, D))``."""
