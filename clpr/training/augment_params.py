"""The training augmentation's parameters, their defaults and bounds, declared once: the config
builds its ``augment`` section from this class (``clpr.config``), and ``clpr.training.augment``
applies them. No torch here, so the config stays light to import."""

from __future__ import annotations

from dataclasses import dataclass, field


def _bounded(default: float, **bounds: float):
    """A field with the bounds the config validates (``clpr.config`` builds its ``augment``
    section from this class: the defaults are declared here only)."""
    return field(default=default, metadata=bounds)


@dataclass(frozen=True)
class AugmentConfig:
    enabled: bool = True
    jitter_sigma: float = 0.001
    jitter_clip: float = 0.002
    remove_max_share: float = _bounded(0.1, ge=0, lt=1)
    translate_sigma: float = 0.01
    erase_prob: float = _bounded(0.4, ge=0, le=1)
    # share of the cloud's extent, per axis; not a config key
    erase_scale: tuple[float, float] = field(default=(0.02, 0.33), metadata={"config": False})
    yaw_max_deg: float = 5.0
    flip_prob: float = _bounded(0.25, ge=0, le=1)
