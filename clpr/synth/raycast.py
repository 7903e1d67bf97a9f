"""Vectorised ray casting against a ``World`` (no Python loop over rays or objects).

Rays are organised in *columns*: a column is an origin and a horizontal azimuth, with E rays at
different elevations (a spinning LiDAR's firing, or one side of a push-broom fan). The plan-view
intersection with every footprint is computed once per (column, object); only the pairs that hit
in plan are expanded to elevations. The nearest hit over all objects and the ground plane wins,
so occlusion is exact.
"""

from __future__ import annotations

import numpy as np

from clpr.synth.primitives import GROUND, World

_EPS = 1e-12


def _box_intervals(world: World, ox, oy, ux, uy):
    b = world.boxes
    cos, sin = np.cos(b.yaw), np.sin(b.yaw)
    dx, dy = ox[:, None] - b.cx, oy[:, None] - b.cy  # (C, O)
    lx, ly = dx * cos + dy * sin, -dx * sin + dy * cos
    dlx = ux[:, None] * cos + uy[:, None] * sin
    dly = -ux[:, None] * sin + uy[:, None] * cos
    dlx = np.where(np.abs(dlx) < _EPS, _EPS, dlx)
    dly = np.where(np.abs(dly) < _EPS, _EPS, dly)
    tx1, tx2 = (-b.hx - lx) / dlx, (b.hx - lx) / dlx
    ty1, ty2 = (-b.hy - ly) / dly, (b.hy - ly) / dly
    d_in = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
    d_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    return d_in, d_out


def _circle_intervals(circles, ox, oy, ux, uy):
    """``circles``: cylinders or spheroids in plan (their ``cx``, ``cy``, ``r``)."""
    cx, cy, r = circles.cx, circles.cy, circles.r
    dx, dy = ox[:, None] - cx, oy[:, None] - cy
    b = ux[:, None] * dx + uy[:, None] * dy
    disc = b * b - (dx * dx + dy * dy - r * r)
    root = np.sqrt(np.maximum(disc, 0.0))
    d_in = np.where(disc >= 0, -b - root, np.inf)
    d_out = np.where(disc >= 0, -b + root, -np.inf)
    return d_in, d_out


def _prism_hits(d_in, d_out, span, oz, slope, cos_el):
    """Nearest hit of each elevation with a vertical prism (``span``: its bottom and top z)
    crossed in plan over [d_in, d_out]."""
    z0, z1 = span
    z_in = oz[:, None] + slope * d_in[:, None]  # (P, E)
    lo, hi = z0[:, None], z1[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        d_top = (hi - oz[:, None]) / slope
        d_bottom = (lo - oz[:, None]) / slope
    d = np.where(
        (z_in >= lo) & (z_in <= hi),
        d_in[:, None],
        np.where(
            (z_in > hi) & (slope < 0), d_top, np.where((z_in < lo) & (slope > 0), d_bottom, np.inf)
        ),
    )
    d = np.where(d <= d_out[:, None], d, np.inf)
    return d / cos_el


def _spheroid_hits(world: World, obj, origin, direction, elevation):
    """``origin`` (ox, oy, oz) and ``direction`` (ux, uy) in plan of each ray, ``elevation``
    (cos, sin) of each beam."""
    (ox, oy, oz), (ux, uy), (cos_el, sin_el) = origin, direction, elevation
    s = world.spheroids
    k = (s.r / s.rz)[obj][:, None]  # scale z so the spheroid becomes a sphere of radius r
    px, py = (ox - s.cx[obj])[:, None], (oy - s.cy[obj])[:, None]
    pz = (oz - s.cz[obj])[:, None] * k
    vx, vy, vz = ux[:, None] * cos_el, uy[:, None] * cos_el, sin_el * k
    a = vx * vx + vy * vy + vz * vz
    b = px * vx + py * vy + pz * vz
    c = px * px + py * py + pz * pz - (s.r[obj] ** 2)[:, None]
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    near, far = (-b - root) / a, (-b + root) / a
    hit = np.where(near > 0, near, np.where(far > 0, far, np.inf))
    return np.where(disc >= 0, hit, np.inf)


def cast(
    world: World,
    origins: np.ndarray,
    azimuths: np.ndarray,
    elevations: np.ndarray,
    max_range: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Cast columns of rays.

    Args:
        origins: (C, 3) sensor positions; azimuths: (C,) radians; elevations: (E,) radians.
    Returns:
        ranges (C, E), ``inf`` where nothing was hit within ``max_range``; kinds (C, E) int.
    """
    origins = np.asarray(origins, float)
    ox, oy, oz = origins[:, 0], origins[:, 1], origins[:, 2]
    ux, uy = np.cos(azimuths), np.sin(azimuths)
    el = np.asarray(elevations, float)[None, :]
    cos_el, sin_el, slope = np.cos(el), np.sin(el), np.tan(el)
    n_cols = len(origins)

    pair_cols, pair_ranges, pair_kinds = [], [], []

    def keep(d_in, d_out, kinds, hits_fn):
        col, obj = np.nonzero((d_out >= np.maximum(d_in, 0.0)) & (d_in <= max_range))
        if len(col):
            pair_cols.append(col)
            pair_ranges.append(hits_fn(col, obj, np.maximum(d_in[col, obj], 0.0), d_out[col, obj]))
            pair_kinds.append(kinds[obj])

    b, c = world.boxes, world.cylinders
    if len(b.cx):
        d_in, d_out = _box_intervals(world, ox, oy, ux, uy)
        keep(
            d_in,
            d_out,
            b.kind,
            lambda col, obj, di, do: _prism_hits(
                di, do, (b.z0[obj], b.z1[obj]), oz[col], slope, cos_el
            ),
        )
    if len(c.cx):
        d_in, d_out = _circle_intervals(c, ox, oy, ux, uy)
        keep(
            d_in,
            d_out,
            c.kind,
            lambda col, obj, di, do: _prism_hits(
                di, do, (c.z0[obj], c.z1[obj]), oz[col], slope, cos_el
            ),
        )
    s = world.spheroids
    if len(s.cx):
        d_in, d_out = _circle_intervals(s, ox, oy, ux, uy)
        keep(
            d_in,
            d_out,
            s.kind,
            lambda col, obj, di, do: _spheroid_hits(
                world, obj, (ox[col], oy[col], oz[col]), (ux[col], uy[col]), (cos_el, sin_el)
            ),
        )

    with np.errstate(divide="ignore"):
        ground = np.where(sin_el < 0, oz[:, None] / -sin_el, np.inf)  # (C, E)
    ranges = np.broadcast_to(ground, (n_cols, el.shape[1])).copy()
    kinds = np.full(ranges.shape, GROUND, dtype=np.int16)
    if pair_cols:
        _reduce_nearest(
            ranges,
            kinds,
            np.concatenate(pair_cols),
            np.concatenate(pair_ranges),
            np.concatenate(pair_kinds),
        )
    kinds[~(ranges <= max_range)] = -1
    ranges[~(ranges <= max_range)] = np.inf
    return ranges, kinds


def _reduce_nearest(ranges, kinds, cols, hits, hit_kinds) -> None:
    order = np.argsort(cols, kind="stable")
    cols, hits, hit_kinds = cols[order], hits[order], hit_kinds[order]
    unique_cols, starts = np.unique(cols, return_index=True)
    nearest = np.minimum.reduceat(hits, starts, axis=0)  # (U, E)
    closer = nearest < ranges[unique_cols]
    ranges[unique_cols] = np.where(closer, nearest, ranges[unique_cols])
    pair, elev = np.nonzero(hits == ranges[cols])  # the winning pair of each ray
    kinds[cols[pair], elev] = hit_kinds[pair]
