"""The preprocessing choices a user sets per dataset to keep a sensor's own geometry
(``clpr prepare ... --crop-radius 30 --max-range 100 --ground none --voxel 0.2``), recorded with
the environment's options like any other choice, so that a ``--reuse`` with other values
rebuilds.

Points per cloud are not among them: every clpr cloud is the PointNetVLAD format's 4096 x 3
(``clpr.data.pointnetvlad``), which the training and evaluation readers rely on.
"""

from __future__ import annotations

from dataclasses import replace

from clpr.data.prepare import Number
from clpr.data.preprocess import PreprocessConfig
from clpr.errors import ClprError


def geometry_options(base: PreprocessConfig) -> dict:
    """The options (``resolve_options`` specs) with ``base``'s values as defaults."""
    ground = ("ransac", "none") if base.ground == "ransac" else ("none", "ransac")
    return {
        "crop_radius": Number(base.crop_radius_m),
        "max_range": Number(base.max_range_m),
        "ground": ground,
        "voxel": Number(base.voxel_start_m),
    }


def preprocess_of(options: dict, base: PreprocessConfig, dataset: str) -> PreprocessConfig:
    """``base`` with the resolved geometry options applied."""
    cfg = replace(
        base,
        crop_radius_m=float(options["crop_radius"]),
        max_range_m=float(options["max_range"]),
        ground=options["ground"],
        voxel_start_m=float(options["voxel"]),
    )
    if cfg.crop_radius_m > cfg.max_range_m:
        raise ClprError(
            f"dataset '{dataset}': --crop-radius {cfg.crop_radius_m:g} exceeds --max-range "
            f"{cfg.max_range_m:g}: the crop would keep nothing the range filter had not removed"
        )
    return cfg
