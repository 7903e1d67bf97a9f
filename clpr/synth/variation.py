"""What differs between two runs over the same route, as between real revisits.

Lane offset and heading jitter, moved/added/removed cars, new pedestrians, seasonal foliage
(canopy size, leafless trees), a few changed buildings, and sensor dropout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clpr.synth import primitives as P
from clpr.synth.worlds import BaseWorld

Range = tuple[float, float]


@dataclass(frozen=True)
class RunVariation:
    lane_offset_m: float = 2.0  # each run keeps a lane offset drawn in +-this
    lane_drift_m: float = 0.5  # plus a slow sinusoidal drift of this amplitude
    along_jitter_m: float = 1.5  # scan positions jitter along the route
    heading_jitter_deg: float = 10.0  # yaw of the scan frame relative to the route
    tilt_deg: float = 1.5  # vehicle roll / pitch
    persistent_car_share: float = 0.5  # parked cars present in every run
    car_occupancy: float = 0.6  # other slots are occupied with this probability, per run
    canopy_scale: Range = (0.75, 1.1)  # seasonal foliage, per run
    leafless_share: float = 0.15  # trees without canopy in a run
    building_change_share: float = 0.03  # buildings removed or re-heighted in a run
    dropout: Range = (0.0, 0.1)  # share of returns lost, per run


@dataclass(frozen=True)
class Lane:
    offset: float
    drift: float
    phase: float
    wavelength: float

    def __call__(self, s: np.ndarray) -> np.ndarray:
        return self.offset + self.drift * np.sin(2 * np.pi * s / self.wavelength + self.phase)


def draw_lane(v: RunVariation, rng: np.random.Generator) -> Lane:
    return Lane(
        rng.uniform(-v.lane_offset_m, v.lane_offset_m),
        v.lane_drift_m,
        rng.uniform(0, 2 * np.pi),
        rng.uniform(150.0, 400.0),
    )


def _cars(base: BaseWorld, v: RunVariation, rng) -> P.Boxes:
    slots = base.car_slots
    if len(slots) == 0:
        return P.concat(P.Boxes, [])
    # A slot's persistence and its persistent car's size come from its position: stable over runs.
    key = (np.abs(np.sin(slots[:, 0] * 12.9898 + slots[:, 1] * 78.233)) * 43758.5453) % 1.0
    persistent = key < v.persistent_car_share
    present = persistent | (rng.random(len(slots)) < v.car_occupancy)
    n = len(slots)
    length = np.where(persistent, 4.2 + 0.8 * key, rng.uniform(3.8, 5.2, n))
    height = np.where(persistent, 1.4 + 0.5 * key, rng.uniform(1.4, 1.95, n))
    yaw = slots[:, 2] + np.where(persistent, 0.0, rng.normal(0, 0.05, n))
    shift = np.where(persistent, 0.0, rng.uniform(-1.5, 1.5, n))
    cx = slots[:, 0] + shift * np.cos(slots[:, 2])
    cy = slots[:, 1] + shift * np.sin(slots[:, 2])
    cars = P.boxes(cx, cy, length / 2, 0.9, yaw, z0=0.15, z1=height, kind=P.CAR)
    return P.take(cars, present)


def _pedestrians(base: BaseWorld, rng) -> P.Cylinders:
    parts = []
    for (lo, hi), spacing in base.pedestrian_bands:
        n = rng.poisson(2 * base.route.length / spacing)
        xy, _ = base.route.pose(
            rng.uniform(0, base.route.length, n),
            rng.choice([-1.0, 1.0], n) * rng.uniform(lo, hi, n),
        )
        parts.append(
            P.cylinders(
                xy[:, 0],
                xy[:, 1],
                rng.uniform(0.2, 0.3, n),
                0.0,
                rng.uniform(1.5, 1.9, n),
                P.PEDESTRIAN,
            )
        )
    return P.concat(P.Cylinders, parts)


def _buildings(base: BaseWorld, v: RunVariation, rng) -> P.Boxes:
    b = base.static.boxes
    changed = (b.kind == P.BUILDING) & (rng.random(len(b.cx)) < v.building_change_share)
    removed = changed & (rng.random(len(b.cx)) < 0.5)
    z1 = np.where(changed & ~removed, b.z1 * rng.uniform(0.6, 1.4, len(b.cx)), b.z1)
    out = P.Boxes(b.cx, b.cy, b.hx, b.hy, b.yaw, b.z0, z1, b.kind)
    return P.take(out, ~removed)


def _trees(base: BaseWorld, v: RunVariation, rng) -> P.World:
    t = base.trees
    scale = rng.uniform(*v.canopy_scale)
    leafy = rng.random(len(t.spheroids.cx)) >= v.leafless_share
    c = t.spheroids
    canopies = P.Spheroids(c.cx, c.cy, c.cz, c.r * scale, c.rz * scale, c.kind)
    return P.World(t.boxes, t.cylinders, P.take(canopies, leafy))


def run_world(base: BaseWorld, v: RunVariation, rng: np.random.Generator) -> P.World:
    """The world as one run sees it."""
    trees = _trees(base, v, rng)
    return P.World.merge(
        [
            P.World(_buildings(base, v, rng), base.static.cylinders, base.static.spheroids),
            trees,
            P.World(_cars(base, v, rng), _pedestrians(base, rng), P.concat(P.Spheroids, [])),
        ]
    )
