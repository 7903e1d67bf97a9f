"""Benchmark sizes. ``tiny`` is for tests (seconds), ``small`` is the main job's default,
``regime`` is the paper's continual-learning regime (>= 700 training scans per environment, so
that a 64-cloud replay memory and a 64-cloud final batch are under 10 % of one, as the paper's
are of Oxford or DCC; >= 300 queries per environment), ``full`` is for benchmarks (>= 300
database places and >= 300 queries per run)."""

from __future__ import annotations

from dataclasses import dataclass

from clpr.errors import ClprError


@dataclass(frozen=True)
class Preset:
    name: str
    route_m: dict[str, float]  # loop length per environment
    multi_session_runs: int  # runs of urban/suburb (all trained on outside the test regions)
    test_fraction: float  # share of the loop inside the test regions
    train_spacing_m: float  # PointNetVLAD "10overlap" style training submaps
    test_spacing_m: float  # multi-session database/query spacing
    revisit_spacing_m: float  # single-session (MulRan-like) scan spacing
    unseen_spacing_m: float  # KITTI-like scan spacing
    sensor_scale: float = 1.0  # < 1 lowers angular resolution (tiny only)


PRESETS = {
    "tiny": Preset(
        "tiny",
        {"urban": 700, "campus": 800, "riverside": 800, "suburb": 700, "unseen": 500},
        2,
        0.3,
        14.0,
        14.0,
        16.0,
        8.0,
        sensor_scale=0.35,
    ),
    "small": Preset(
        "small",
        {"urban": 2400, "campus": 2000, "riverside": 2000, "suburb": 2400, "unseen": 900},
        3,
        0.4,
        10.0,
        10.0,
        5.0,
        3.0,
    ),
    "regime": Preset(
        "regime",
        {"urban": 3800, "campus": 3000, "riverside": 3000, "suburb": 3800, "unseen": 1000},
        3,
        0.3,
        10.0,
        10.0,
        5.0,
        3.0,
    ),
    "full": Preset(
        "full",
        {"urban": 8000, "campus": 4200, "riverside": 4200, "suburb": 8000, "unseen": 1500},
        4,
        0.4,
        10.0,
        10.0,
        5.0,
        3.0,
    ),
}


def get_preset(name: str) -> Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise ClprError(f"unknown preset '{name}'; valid: {', '.join(PRESETS)}") from None
