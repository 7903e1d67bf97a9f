"""Where an environment's scans live and how it is trained and evaluated.

A real dataset's layout is a constant in its reader; the synthetic generator writes the layout of
each environment it makes to ``<root>/<env>/layout.json``, so ``clpr prepare`` treats both alike.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

from clpr.errors import ClprError

EvalStyle = Literal["multi_session", "single_session"]


@dataclass(frozen=True)
class Thresholds:
    """Metric thresholds of one environment, in metres (and seconds for the revisit window)."""

    train_positive_m: float | None  # training positive: closer than this (excluding self)
    train_negative_m: float | None  # training negative: farther than this
    test_m: float  # a retrieved place is correct when closer than this
    time_window_s: float | None = None  # single-session: database = scans older than this
    # correct (and a revisit) at exactly test_m too: LoGG3D-Net's KITTI ``<= 3`` (InCloud's
    # MulRan and the multi-session sets use ``<``)
    test_inclusive: bool = False


# The paper's per-family thresholds (KDF Sec. V-A; InCloud 4-step.yaml; LoGG3D-Net KITTI eval).
OXFORD_THRESHOLDS = Thresholds(10.0, 50.0, 25.0)  # Oxford and In-house
MULRAN_THRESHOLDS = Thresholds(10.0, 20.0, 10.0, 90.0)  # DCC and Riverside
# KITTI: generalisation only, never trained on
KITTI_THRESHOLDS = Thresholds(None, None, 3.0, 30.0, test_inclusive=True)


@dataclass(frozen=True)
class EnvironmentLayout:
    """An environment of a ``benchmark_datasets``-style root."""

    name: str
    eval_style: EvalStyle
    thresholds: Thresholds
    train_runs: tuple[str, ...]  # runs whose train folder gives training tuples
    test_runs: tuple[str, ...]  # runs evaluated (database/query runs, or revisit sequences)
    train_folder: str = "pointcloud_20m_10overlap"
    train_csv: str = "pointcloud_locations_20m_10overlap.csv"
    test_folder: str = "pointcloud_20m"
    test_csv: str = "pointcloud_locations_20m.csv"
    # Test regions as (northing_min, easting_min, northing_max, easting_max): for the record only,
    # the train folders already exclude them.
    test_boxes: tuple[tuple[float, float, float, float], ...] = field(default_factory=tuple)

    def to_json(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_json(data: dict, source: str | Path) -> "EnvironmentLayout":
        try:
            th = Thresholds(**data.pop("thresholds"))
            data["train_runs"] = tuple(data["train_runs"])
            data["test_runs"] = tuple(data["test_runs"])
            data["test_boxes"] = tuple(tuple(b) for b in data.get("test_boxes", ()))
            layout = EnvironmentLayout(thresholds=th, **data)
        except (KeyError, TypeError) as exc:
            raise ClprError(f"{source}: invalid environment layout ({exc})") from None
        if layout.eval_style not in ("multi_session", "single_session"):
            raise ClprError(
                f"{source}: eval_style must be multi_session or single_session, "
                f"got '{layout.eval_style}'"
            )
        return layout


LAYOUT_FILE = "layout.json"


def read_layout(env_dir: Path) -> EnvironmentLayout:
    path = env_dir / LAYOUT_FILE
    if not path.is_file():
        raise ClprError(f"{path}: environment layout not found (is {env_dir} a clpr synth root?)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ClprError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return EnvironmentLayout.from_json(data, path)
