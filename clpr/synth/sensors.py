"""Simulated LiDARs: a spinning multi-beam scanner and a push-broom 2-D scanner on a moving car."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from clpr.synth.primitives import World
from clpr.synth.raycast import cast
from clpr.synth.route import Route


@dataclass(frozen=True)
class Spinning:
    """A 360-degree multi-beam LiDAR (Ouster OS1-64, Velodyne HDL-64, ...): one scan per pose."""

    name: str
    beams: int
    elev_min_deg: float
    elev_max_deg: float
    azimuth_steps: int
    max_range_m: float
    height_m: float = 1.8
    noise_m: float = 0.02

    def scaled(self, factor: float) -> "Spinning":
        return replace(self, azimuth_steps=max(64, int(self.azimuth_steps * factor)))


@dataclass(frozen=True)
class Pushbroom:
    """A 2-D scanner (SICK LMS-151) sweeping a vertical fan across the car, accumulated over
    ``submap_m`` of travel into one submap, as the Oxford RobotCar submaps of PointNetVLAD."""

    name: str
    fan_rays: int  # rays per side of the fan
    elev_min_deg: float
    elev_max_deg: float
    pose_spacing_m: float
    submap_m: float
    max_range_m: float
    height_m: float = 2.0
    noise_m: float = 0.02

    def scaled(self, factor: float) -> "Pushbroom":
        return replace(
            self,
            fan_rays=max(32, int(self.fan_rays * factor)),
            pose_spacing_m=self.pose_spacing_m / max(factor, 1e-3) ** 0.5,
        )


Sensor = Spinning | Pushbroom
LateralFn = Callable[[np.ndarray], np.ndarray]


def _points(origins, azimuths, elevations, ranges, rng, noise, *, dropout):
    hit = np.isfinite(ranges) & (rng.random(ranges.shape) >= dropout)
    col, el = np.nonzero(hit)
    r = ranges[col, el] + rng.normal(0.0, noise, len(col))
    e, a = elevations[el], azimuths[col]
    direction = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=1)
    return origins[col] + r[:, None] * direction


def simulate(
    sensor: Sensor,
    world: World,
    route: Route,
    s: float,
    lateral: LateralFn,
    reach_m: float,
    *,
    rng: np.random.Generator,
    dropout: float = 0.0,
):
    """World-frame points of one scan (or submap) centred at arc length ``s``.

    ``reach_m``: nothing farther than this from the scan centre is kept later (the crop), so
    objects beyond it are not cast, which bounds the cost without changing the kept points.
    Returns (points (M, 3), centre xy (2,), route heading at s).
    """
    centre, heading = route.pose(np.array([s]), lateral(np.array([s])))
    if isinstance(sensor, Spinning):
        rng_m = min(sensor.max_range_m, reach_m)
        origins = np.array([[centre[0, 0], centre[0, 1], sensor.height_m]])
        az = (
            heading[0]
            + rng.uniform(0, 2 * np.pi)
            + np.linspace(0, 2 * np.pi, sensor.azimuth_steps, False)
        )
        origins = np.repeat(origins, len(az), axis=0)
        near = world.near(centre[0, 0], centre[0, 1], rng_m)
    else:
        n_poses = max(2, int(round(sensor.submap_m / sensor.pose_spacing_m)))
        s_k = s + np.linspace(-sensor.submap_m / 2, sensor.submap_m / 2, n_poses)
        xy, head = route.pose(s_k, lateral(s_k))
        rng_m = min(sensor.max_range_m, reach_m + sensor.submap_m / 2)
        origins = np.column_stack([np.repeat(xy, 2, axis=0), np.full(2 * n_poses, sensor.height_m)])
        az = np.repeat(head, 2) + np.tile([np.pi / 2, -np.pi / 2], n_poses)
        near = world.near(centre[0, 0], centre[0, 1], rng_m + sensor.submap_m / 2)
    elevations = np.radians(
        np.linspace(
            sensor.elev_min_deg,
            sensor.elev_max_deg,
            sensor.beams if isinstance(sensor, Spinning) else sensor.fan_rays,
        )
    )
    ranges, _ = cast(near, origins, az, elevations, rng_m)
    pts = _points(origins, az, elevations, ranges, rng, sensor.noise_m, dropout=dropout)
    return pts, centre[0], float(heading[0])


def to_local(
    points: np.ndarray, centre: np.ndarray, height: float, yaw: float, roll: float, pitch: float
) -> np.ndarray:
    """World points into the vehicle frame at ``centre`` heading ``yaw`` with a small roll/pitch."""
    p = points - np.array([centre[0], centre[1], height])
    cy, sy = np.cos(-yaw), np.sin(-yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    return p @ (ry @ rx @ rz).T
