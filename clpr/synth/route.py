"""Closed driving routes, parametrised by arc length."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial import cKDTree

RouteStyle = Literal["grid", "curvy"]


@dataclass
class Route:
    points: np.ndarray  # (M, 2) closed polyline, ~1 m spacing, last point != first
    arc: np.ndarray  # (M,) arc length at each point
    length: float

    def __post_init__(self) -> None:
        self._tree = cKDTree(self.points)

    def pose(self, s: np.ndarray, lateral: np.ndarray | float = 0.0):
        """Positions (K, 2) and headings (K,) at arc lengths ``s``, ``lateral`` m to the left."""
        s = np.mod(np.asarray(s, float), self.length)
        closed = np.vstack([self.points, self.points[:1]])
        arc = np.append(self.arc, self.length)
        i = np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(self.points) - 1)
        seg = closed[i + 1] - closed[i]
        t = ((s - arc[i]) / np.maximum(arc[i + 1] - arc[i], 1e-9))[:, None]
        xy = closed[i] + t * seg
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        normal = np.stack([-np.sin(heading), np.cos(heading)], axis=1)
        return xy + np.asarray(lateral, float).reshape(-1, 1) * normal, heading

    def distance(self, xy: np.ndarray) -> np.ndarray:
        """Approximate distance (to ~0.5 m) from points (K, 2) to the route."""
        return self._tree.query(np.asarray(xy, float).reshape(-1, 2))[0]


def _resample(vertices: np.ndarray, step: float = 1.0) -> Route:
    closed = np.vstack([vertices, vertices[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    total = arc[-1]
    s = np.arange(0.0, total, step)
    x = np.interp(s, arc, closed[:, 0])
    y = np.interp(s, arc, closed[:, 1])
    return Route(np.stack([x, y], axis=1), s, float(total))


def _grid_loop(length: float, rng: np.random.Generator) -> np.ndarray:
    """A rectangle with rounded 90-degree corners (a city-block loop)."""
    aspect = rng.uniform(0.6, 1.4)
    w = length / (2 * (1 + aspect))
    h = aspect * w
    corner, n = min(10.0, 0.1 * w), 12
    centres = [
        (w - corner, h - corner),
        (corner, h - corner),
        (corner, corner),
        (w - corner, corner),
    ]
    pts = []
    for k, (cx, cy) in enumerate(centres):
        a = np.linspace(0, np.pi / 2, n) + k * np.pi / 2
        pts.append(np.stack([cx + corner * np.cos(a), cy + corner * np.sin(a)], axis=1))
    return np.vstack(pts)


def _curvy_loop(length: float, rng: np.random.Generator) -> np.ndarray:
    """A star-shaped smooth loop: radius modulated by a few low harmonics (never self-crossing)."""
    theta = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    radius = np.ones_like(theta)
    for k in (2, 3, 4):
        radius += rng.uniform(0.04, 0.14) / k * np.cos(k * theta + rng.uniform(0, 2 * np.pi))
    pts = np.stack([radius * np.cos(theta), radius * np.sin(theta)], axis=1)
    perimeter = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1).sum()
    return pts * (length / perimeter)


def make_route(style: RouteStyle, length: float, rng: np.random.Generator) -> Route:
    vertices = _grid_loop(length, rng) if style == "grid" else _curvy_loop(length, rng)
    return _resample(vertices)
