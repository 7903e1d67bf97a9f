"""The five synthetic environments, mirroring the paper's datasets.

Consecutive training environments differ in *world statistics* (what lines the streets), which a
prototype showed is what makes a model forget; the sensor differs too, as an extra stressor.
See ``../shared/reference/synthetic-benchmark-findings.md`` and docs/synthetic.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from clpr.data.layout import (
    KITTI_THRESHOLDS,
    MULRAN_THRESHOLDS,
    OXFORD_THRESHOLDS,
    EvalStyle,
    Thresholds,
)
from clpr.data.preprocess import RAW_SCAN_PREPROCESS, PreprocessConfig
from clpr.errors import ClprError
from clpr.synth.sensors import Pushbroom, Sensor, Spinning
from clpr.synth.variation import RunVariation
from clpr.synth.worlds import Along, Frontage, Scatter, TreeShape, WorldStats

OUSTER_64 = Spinning(
    "ouster-os1-64",
    beams=64,
    elev_min_deg=-22.5,
    elev_max_deg=22.5,
    azimuth_steps=1024,
    max_range_m=120.0,
    height_m=1.9,
    noise_m=0.02,
)
HDL_64 = Spinning(
    "velodyne-hdl-64",
    beams=64,
    elev_min_deg=-24.8,
    elev_max_deg=2.0,
    azimuth_steps=1024,
    max_range_m=100.0,
    height_m=1.73,
    noise_m=0.02,
)
LMS_151 = Pushbroom(
    "sick-lms-151-pushbroom",
    fan_rays=240,
    elev_min_deg=-55.0,
    elev_max_deg=85.0,
    pose_spacing_m=0.25,
    submap_m=20.0,
    max_range_m=50.0,
    height_m=2.2,
    noise_m=0.012,
)

# PointNetVLAD-style submaps are normalised by mean distance; MulRan/KITTI-style by max |coord|.
PNV_PREPROCESS = PreprocessConfig(max_range_m=50.0, crop_radius_m=30.0, normalise="mean_distance")
MULRAN_PREPROCESS = RAW_SCAN_PREPROCESS  # the same function and settings as real raw scans


@dataclass(frozen=True)
class EnvironmentSpec:
    name: str
    mirrors: str  # the real dataset this environment stands in for
    world: WorldStats
    sensor: Sensor
    preprocess: PreprocessConfig
    eval_style: EvalStyle
    thresholds: Thresholds
    trainable: bool = True
    speed_mps: float = 8.0
    variation: RunVariation = field(default_factory=RunVariation)


URBAN = EnvironmentSpec(
    "urban",
    "Oxford RobotCar (PointNetVLAD submaps)",
    WorldStats(
        "grid",
        frontages=(
            Frontage(),  # street walls 10-30 m wide, 10-40 m tall, 7-11 m setback
            Frontage(width=(12, 30), gap=(2, 10), setback=(24, 32), height=(12, 45), fill=0.3),
        ),  # a taller second row, 30 % of plots
        along=(
            Along("pole", (20, 30), (5.5, 6.5)),
            Along("car", (10, 14), (3.6, 4.0), 0.8),
            Along("pedestrian", (12, 20), (5.0, 6.8)),
            Along("tree", (35, 60), (5.8, 6.6), 0.4),
        ),
        tree=TreeShape((2.5, 4.0), (1.5, 2.5), (0.9, 1.2)),
    ),
    LMS_151,
    PNV_PREPROCESS,
    "multi_session",
    OXFORD_THRESHOLDS,
    speed_mps=8.0,
)

CAMPUS = EnvironmentSpec(
    "campus",
    "MulRan DCC",
    WorldStats(
        "curvy",
        frontages=(
            Frontage(
                width=(30, 80),
                gap=(10, 40),
                setback=(15, 30),
                depth=(20, 50),
                height=(10, 25),
                fill=0.7,
            ),
        ),
        along=(
            Along("pole", (30, 50), (5.0, 7.0)),
            Along("car", (25, 40), (3.6, 4.0), 0.4),
            Along("pedestrian", (6, 10), (4.5, 12.0)),
            Along("tree", (8, 14), (5.0, 8.0), 0.8),
        ),
        scatter=(Scatter("tree", 7.0, (8.0, 40.0)),),
        tree=TreeShape((2.0, 4.0), (2.0, 4.0), (0.8, 1.3)),
    ),
    OUSTER_64,
    MULRAN_PREPROCESS,
    "single_session",
    MULRAN_THRESHOLDS,
    speed_mps=6.0,
)

RIVERSIDE = EnvironmentSpec(
    "riverside",
    "MulRan Riverside",
    WorldStats(
        "curvy",
        frontages=(
            Frontage(
                width=(10, 25),
                gap=(40, 150),
                setback=(18, 40),
                depth=(10, 20),
                height=(4, 12),
                fill=0.5,
            ),
        ),
        along=(
            Along("rail", (30, 160), (4.3, 4.7), 0.7, length=(30, 150)),
            Along("pole", (35, 50), (5.0, 6.0)),
            Along("bush", (3, 8), (5.0, 9.0), 0.7),
            Along("car", (60, 120), (3.6, 4.0), 0.2),
        ),
        scatter=(Scatter("tree", 22.0, (6.0, 30.0)), Scatter("bush", 15.0, (5.0, 25.0))),
        tree=TreeShape((1.0, 3.0), (1.5, 3.5), (1.0, 2.0)),
    ),
    OUSTER_64,
    MULRAN_PREPROCESS,
    "single_session",
    MULRAN_THRESHOLDS,
    speed_mps=7.0,
)

SUBURB = EnvironmentSpec(
    "suburb",
    "In-house (PointNetVLAD, Singapore)",
    WorldStats(
        "grid",
        frontages=(
            Frontage(
                width=(8, 14), gap=(6, 16), setback=(10, 16), depth=(8, 14), height=(3.5, 8.0)
            ),
        ),
        along=(
            Along("fence", (8, 20), (6.5, 8.0), 0.7, length=(6, 18)),
            Along("tree", (10, 20), (8.0, 20.0), 0.7),
            Along("pole", (25, 40), (5.0, 6.0)),
            Along("car", (12, 25), (3.6, 4.0), 0.5),
            Along("bush", (6, 12), (6.0, 9.0), 0.5),
            Along("pedestrian", (30, 50), (4.5, 6.0)),
        ),
        tree=TreeShape((1.5, 3.0), (1.5, 3.0), (0.8, 1.2)),
    ),
    HDL_64,
    PNV_PREPROCESS,
    "multi_session",
    OXFORD_THRESHOLDS,
    speed_mps=8.0,
)

UNSEEN = EnvironmentSpec(
    "unseen",
    "KITTI odometry (generalisation only)",
    WorldStats(
        "grid",
        frontages=(
            Frontage(
                width=(10, 25), gap=(0, 6), setback=(5, 8), depth=(10, 15), height=(6, 18), fill=0.8
            ),
        ),
        along=(
            Along("car", (5.5, 7.0), (3.4, 3.8), 0.85),
            Along("tree", (12, 18), (4.2, 4.8), 0.6),
            Along("pole", (25, 35), (4.2, 4.8)),
            Along("pedestrian", (20, 30), (4.0, 4.8)),
        ),
        road_half_width=2.8,
    ),
    HDL_64,
    MULRAN_PREPROCESS,
    "single_session",
    KITTI_THRESHOLDS,
    trainable=False,
    speed_mps=8.0,
    variation=RunVariation(lane_offset_m=1.0, lane_drift_m=0.3),
)

ENVIRONMENTS: dict[str, EnvironmentSpec] = {
    e.name: e for e in (URBAN, CAMPUS, RIVERSIDE, SUBURB, UNSEEN)
}


def get_environment(name: str) -> EnvironmentSpec:
    try:
        return ENVIRONMENTS[name]
    except KeyError:
        raise ClprError(f"unknown environment '{name}'; valid: {', '.join(ENVIRONMENTS)}") from None
