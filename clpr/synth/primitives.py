"""World geometry: three primitive families, stored as structure-of-arrays for vectorised casting.

* boxes: oriented rectangles in plan (centre, half sizes, yaw), extruded from z0 to z1
  (buildings, walls, fences, guard rails, cars);
* cylinders: vertical, from z0 to z1 (poles, trunks, pedestrians);
* spheroids: horizontal radius r, vertical radius rz, centred at height cz (canopies, bushes).
The ground is the plane z = 0 and is handled by the caster.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

# Semantic kinds, kept per primitive so run variation (cars, pedestrians, foliage) can find them.
GROUND, BUILDING, WALL, FENCE, POLE, TRUNK, CANOPY, CAR, PEDESTRIAN, BUSH, RAIL = range(11)
KIND_NAMES = (
    "ground",
    "building",
    "wall",
    "fence",
    "pole",
    "trunk",
    "canopy",
    "car",
    "pedestrian",
    "bush",
    "rail",
)


@dataclass
class Boxes:
    cx: np.ndarray
    cy: np.ndarray
    hx: np.ndarray  # half length along the box's own x axis
    hy: np.ndarray
    yaw: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    kind: np.ndarray


@dataclass
class Cylinders:
    cx: np.ndarray
    cy: np.ndarray
    r: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    kind: np.ndarray


@dataclass
class Spheroids:
    cx: np.ndarray
    cy: np.ndarray
    cz: np.ndarray
    r: np.ndarray  # horizontal radius
    rz: np.ndarray  # vertical radius
    kind: np.ndarray


def _empty(cls):
    return cls(**{f.name: np.zeros(0) for f in fields(cls)})


def concat(cls, parts: list):
    """Concatenate several Boxes (or Cylinders, Spheroids) into one."""
    if not parts:
        return _empty(cls)
    return cls(
        **{
            f.name: np.concatenate([np.asarray(getattr(p, f.name), float) for p in parts])
            for f in fields(cls)
        }
    )


def take(obj, mask: np.ndarray):
    """The rows of a Boxes/Cylinders/Spheroids where ``mask`` is true."""
    return type(obj)(**{f.name: getattr(obj, f.name)[mask] for f in fields(obj)})


def _len(obj) -> int:
    return len(obj.cx)


@dataclass
class World:
    boxes: Boxes
    cylinders: Cylinders
    spheroids: Spheroids

    @staticmethod
    def merge(worlds: list["World"]) -> "World":
        return World(
            concat(Boxes, [w.boxes for w in worlds]),
            concat(Cylinders, [w.cylinders for w in worlds]),
            concat(Spheroids, [w.spheroids for w in worlds]),
        )

    @staticmethod
    def empty() -> "World":
        return World(_empty(Boxes), _empty(Cylinders), _empty(Spheroids))

    def select(self, boxes: np.ndarray, cylinders: np.ndarray, spheroids: np.ndarray) -> "World":
        return World(
            take(self.boxes, boxes),
            take(self.cylinders, cylinders),
            take(self.spheroids, spheroids),
        )

    def near(self, x: float, y: float, radius: float) -> "World":
        """Primitives whose plan footprint may come within ``radius`` of (x, y)."""
        b, c, s = self.boxes, self.cylinders, self.spheroids
        reach_b = np.hypot(b.hx, b.hy)
        keep_b = np.hypot(b.cx - x, b.cy - y) <= radius + reach_b
        keep_c = np.hypot(c.cx - x, c.cy - y) <= radius + c.r
        keep_s = np.hypot(s.cx - x, s.cy - y) <= radius + s.r
        return self.select(keep_b, keep_c, keep_s)

    def count(self) -> int:
        return _len(self.boxes) + _len(self.cylinders) + _len(self.spheroids)


def boxes(cx, cy, hx, hy, yaw, *, z0, z1, kind) -> Boxes:
    n = len(np.atleast_1d(cx))
    as_arr = lambda v: np.broadcast_to(np.asarray(v, float), (n,)).copy()  # noqa: E731
    return Boxes(*(as_arr(v) for v in (cx, cy, hx, hy, yaw, z0, z1, kind)))


def cylinders(cx, cy, r, z0, z1, kind) -> Cylinders:
    n = len(np.atleast_1d(cx))
    as_arr = lambda v: np.broadcast_to(np.asarray(v, float), (n,)).copy()  # noqa: E731
    return Cylinders(*(as_arr(v) for v in (cx, cy, r, z0, z1, kind)))


def spheroids(cx, cy, cz, r, rz, kind) -> Spheroids:
    n = len(np.atleast_1d(cx))
    as_arr = lambda v: np.broadcast_to(np.asarray(v, float), (n,)).copy()  # noqa: E731
    return Spheroids(*(as_arr(v) for v in (cx, cy, cz, r, rz, kind)))
