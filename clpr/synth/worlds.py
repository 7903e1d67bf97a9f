"""Procedural worlds along a route: what each environment's streets are lined with.

A world is static geometry (buildings, fences, rails, poles, trees, bushes) plus *slots* for what
changes between runs (parked cars, pedestrians); ``variation.py`` turns it into one run's world.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clpr.synth import primitives as P
from clpr.synth.route import Route, RouteStyle, make_route

Range = tuple[float, float]


@dataclass(frozen=True)
class Frontage:
    """A row of boxes facing the street (buildings, houses), on both sides."""

    width: Range = (10.0, 30.0)  # along the street, m
    gap: Range = (0.0, 4.0)
    setback: Range = (7.0, 11.0)  # lateral distance of the front face from the route, m
    depth: Range = (10.0, 20.0)
    height: Range = (10.0, 40.0)
    fill: float = 1.0  # probability that a plot is built on
    kind: int = P.BUILDING


@dataclass(frozen=True)
class Along:
    """Objects repeated along the street at a lateral band (poles, cars, trees, fences, ...)."""

    kind: str  # pole | car | tree | bush | pedestrian | fence | rail | wall
    spacing: Range  # m along the street between candidates
    lateral: Range  # m from the route
    prob: float = 1.0
    length: Range = (10.0, 40.0)  # for linear things (fence, rail, wall)


@dataclass(frozen=True)
class Scatter:
    """Objects scattered over a lateral band at an areal density (woods, parks)."""

    kind: str  # tree | bush
    per_1000m2: float
    lateral: Range


@dataclass(frozen=True)
class TreeShape:
    trunk_height: Range = (2.0, 4.0)
    canopy_radius: Range = (1.5, 3.5)
    canopy_aspect: Range = (0.8, 1.4)  # vertical / horizontal radius


@dataclass(frozen=True)
class WorldStats:
    route_style: RouteStyle
    frontages: tuple[Frontage, ...] = ()
    along: tuple[Along, ...] = ()
    scatter: tuple[Scatter, ...] = ()
    tree: TreeShape = field(default_factory=TreeShape)
    road_half_width: float = 3.0  # nothing static closer to the route than this


@dataclass
class BaseWorld:
    """Static geometry plus the slots that vary between runs."""

    route: Route
    static: P.World
    trees: P.World  # trunks (cylinders) and canopies (spheroids), index-aligned per tree
    car_slots: np.ndarray  # (K, 3) x, y, yaw
    pedestrian_bands: list[tuple[Range, float]]  # (lateral band, spacing m)


def _uniform(rng: np.random.Generator, rng_range: Range, n: int | None = None):
    return rng.uniform(rng_range[0], rng_range[1], size=n)


def _clear_of_road(route: Route, cx, cy, hx, hy, yaw, *, clearance: float) -> np.ndarray:
    """True where a box's corners and edge midpoints are all >= clearance from the route."""
    u = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    v = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    px = (
        cx[:, None]
        + np.cos(yaw)[:, None] * u * hx[:, None]
        - np.sin(yaw)[:, None] * v * hy[:, None]
    )
    py = (
        cy[:, None]
        + np.sin(yaw)[:, None] * u * hx[:, None]
        + np.cos(yaw)[:, None] * v * hy[:, None]
    )
    d = route.distance(np.stack([px.ravel(), py.ravel()], axis=1)).reshape(px.shape)
    return (d >= clearance).all(axis=1)


def _frontage(route: Route, f: Frontage, rng, clearance: float) -> P.Boxes:
    parts = []
    for side in (1.0, -1.0):
        s, plots = rng.uniform(0, 5), []
        while s < route.length:
            w = _uniform(rng, f.width)
            plots.append((s + w / 2, w))
            s += w + _uniform(rng, f.gap)
        s_mid, width = np.array(plots).T
        n = len(s_mid)
        depth, setback = _uniform(rng, f.depth, n), _uniform(rng, f.setback, n)
        xy, heading = route.pose(s_mid, side * (setback + depth / 2))
        height = _uniform(rng, f.height, n)
        b = P.boxes(xy[:, 0], xy[:, 1], width / 2, depth / 2, heading, z0=0.0, z1=height,
                    kind=f.kind)  # fmt: skip
        keep = (rng.random(n) < f.fill) & _clear_of_road(
            route, b.cx, b.cy, b.hx, b.hy, b.yaw, clearance=clearance
        )
        parts.append(P.take(b, keep))
    return P.concat(P.Boxes, parts)


def _along_positions(route: Route, a: Along, rng):
    """Candidate (s, side, lateral) triples for an Along spec, both sides of the street."""
    out = []
    for side in (1.0, -1.0):
        gaps = _uniform(rng, a.spacing, int(route.length / max(a.spacing[0], 0.5)) + 2)
        s = np.cumsum(gaps) - rng.uniform(0, gaps[0])
        s = s[(s >= 0) & (s < route.length)]
        s = s[rng.random(len(s)) < a.prob]
        out.append((s, np.full(len(s), side), _uniform(rng, a.lateral, len(s))))
    s, side, lat = (np.concatenate(x) for x in zip(*out))
    return s, side, lat


def _linear(route: Route, a: Along, rng, kind: int, half_thick: float, z0: float, *, height: Range):
    s, side, lat = _along_positions(route, a, rng)
    length = _uniform(rng, a.length, len(s))
    xy, heading = route.pose(s, side * lat)
    top = _uniform(rng, height, len(s))
    return P.boxes(xy[:, 0], xy[:, 1], length / 2, half_thick, heading, z0=z0, z1=top, kind=kind)


def _trees(xy: np.ndarray, shape: TreeShape, rng) -> P.World:
    n = len(xy)
    trunk_h = _uniform(rng, shape.trunk_height, n)
    radius = _uniform(rng, shape.canopy_radius, n)
    rz = radius * _uniform(rng, shape.canopy_aspect, n)
    trunks = P.cylinders(xy[:, 0], xy[:, 1], rng.uniform(0.12, 0.35, n), 0.0, trunk_h + rz, P.TRUNK)
    canopies = P.spheroids(xy[:, 0], xy[:, 1], trunk_h + 0.8 * rz, radius, rz, P.CANOPY)
    return P.World(P.World.empty().boxes, trunks, canopies)


def _bushes(xy: np.ndarray, rng) -> P.Spheroids:
    n = len(xy)
    r, rz = rng.uniform(0.6, 1.6, n), rng.uniform(0.4, 1.0, n)
    return P.spheroids(xy[:, 0], xy[:, 1], 0.6 * rz, r, rz, P.BUSH)


def _scatter_xy(route: Route, sc: Scatter, rng) -> np.ndarray:
    band = sc.lateral[1] - sc.lateral[0]
    n = rng.poisson(sc.per_1000m2 * 2 * band * route.length / 1000.0)
    s = rng.uniform(0, route.length, n)
    side = rng.choice([-1.0, 1.0], n)
    xy, _ = route.pose(s, side * _uniform(rng, sc.lateral, n))
    return xy


def _outside_boxes(xy: np.ndarray, b: P.Boxes, margin: float = 1.0) -> np.ndarray:
    """True for points not inside (or within ``margin`` of) any box footprint."""
    if len(xy) == 0 or len(b.cx) == 0:
        return np.ones(len(xy), bool)
    dx, dy = xy[:, 0:1] - b.cx, xy[:, 1:2] - b.cy
    lx = np.abs(dx * np.cos(b.yaw) + dy * np.sin(b.yaw))
    ly = np.abs(-dx * np.sin(b.yaw) + dy * np.cos(b.yaw))
    return ~((lx <= b.hx + margin) & (ly <= b.hy + margin)).any(axis=1)


def generate_world(stats: WorldStats, route_length: float, rng: np.random.Generator) -> BaseWorld:
    route = make_route(stats.route_style, route_length, rng)
    clear = stats.road_half_width
    boxes = [_frontage(route, f, rng, clear) for f in stats.frontages]
    cyl, sph, tree_xy, car_slots, peds = [], [], [], [], []
    for a in stats.along:
        if a.kind in ("fence", "rail", "wall"):
            kind, thick, z0, h = {
                "fence": (P.FENCE, 0.05, 0.0, (1.0, 1.8)),
                "rail": (P.RAIL, 0.1, 0.3, (0.8, 0.9)),
                "wall": (P.WALL, 0.2, 0.0, (2.0, 3.5)),
            }[a.kind]
            b = _linear(route, a, rng, kind, thick, z0, height=h)
            keep = _clear_of_road(route, b.cx, b.cy, b.hx, b.hy, b.yaw, clearance=clear)
            boxes.append(P.take(b, keep))
            continue
        if a.kind == "pedestrian":
            peds.append((a.lateral, float(np.mean(a.spacing))))
            continue
        s, side, lat = _along_positions(route, a, rng)
        xy, heading = route.pose(s, side * lat)
        if a.kind == "pole":
            cyl.append(
                P.cylinders(
                    xy[:, 0],
                    xy[:, 1],
                    rng.uniform(0.1, 0.2, len(s)),
                    0.0,
                    rng.uniform(5.0, 9.0, len(s)),
                    P.POLE,
                )
            )
        elif a.kind == "car":
            car_slots.append(np.column_stack([xy, heading + rng.normal(0, 0.03, len(s))]))
        elif a.kind == "tree":
            tree_xy.append(xy)
        elif a.kind == "bush":
            sph.append(_bushes(xy, rng))
    static_boxes = P.concat(P.Boxes, boxes)
    for sc in stats.scatter:
        xy = _scatter_xy(route, sc, rng)
        if sc.kind == "tree":
            tree_xy.append(xy)
        else:
            sph.append(_bushes(xy, rng))
    all_tree_xy = np.concatenate(tree_xy) if tree_xy else np.zeros((0, 2))
    all_tree_xy = all_tree_xy[_outside_boxes(all_tree_xy, static_boxes)]
    all_tree_xy = all_tree_xy[route.distance(all_tree_xy) >= clear]
    bushes = P.concat(P.Spheroids, sph)
    bush_ok = _outside_boxes(np.column_stack([bushes.cx, bushes.cy]), static_boxes, 0.5)
    bush_ok &= route.distance(np.column_stack([bushes.cx, bushes.cy])) >= clear
    static = P.World(static_boxes, P.concat(P.Cylinders, cyl), P.take(bushes, bush_ok))
    slots = np.concatenate(car_slots) if car_slots else np.zeros((0, 3))
    return BaseWorld(route, static, _trees(all_tree_xy, stats.tree, rng), slots, peds)
