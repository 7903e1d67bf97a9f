"""The vectorised caster against analytic cases and a straightforward per-ray reference."""

import math

import numpy as np
import pytest

from clpr.synth import primitives as P
from clpr.synth.raycast import cast


def _world(boxes=(), cyls=(), sphs=()):
    def pack(rows, maker, n):
        if not rows:
            return maker(*([np.zeros(0)] * n))
        return maker(*np.array(rows, float).T)

    def boxes_of(cx, cy, hx, hy, yaw, z0, z1, kind):
        return P.boxes(cx, cy, hx, hy, yaw, z0=z0, z1=z1, kind=kind)

    return P.World(
        pack(list(boxes), boxes_of, 8),
        pack(list(cyls), P.cylinders, 6),
        pack(list(sphs), P.spheroids, 6),
    )


def test_analytic_hits_and_occlusion():
    world = _world(
        boxes=[(10, 0, 1, 5, 0, 0, 3, P.BUILDING), (20, 0, 1, 20, 0, 0, 30, P.WALL)],
        cyls=[(0, 5, 0.5, 0, 4, P.POLE)],
        sphs=[(-10, 0, 2, 2, 2, P.CANOPY)],
    )
    origins = np.array([[0, 0, 1.8]] * 4)
    az = np.array([0, np.pi / 2, np.pi, -np.pi / 2])
    el = np.radians([-10.0, 0.0, 10.0])
    r, k = cast(world, origins, az, el, 50.0)
    assert r[0, 0] == pytest.approx(9 / math.cos(math.radians(10)))  # facade of the first box
    assert k[0, 0] == P.BUILDING
    assert r[0, 2] == pytest.approx(19 / math.cos(math.radians(10)))  # over box 1, onto the wall
    assert k[0, 2] == P.WALL
    assert r[1, 1] == pytest.approx(4.5) and k[1, 1] == P.POLE
    assert r[2, 1] == pytest.approx(10 - math.sqrt(4 - 0.2**2)) and k[2, 1] == P.CANOPY
    assert r[3, 0] == pytest.approx(1.8 / math.sin(math.radians(10))) and k[3, 0] == P.GROUND
    assert np.isinf(r[3, 1]) and k[3, 1] == -1  # sky


def test_roof_is_hit_from_above():
    world = _world(boxes=[(10, 0, 3, 3, 0.3, 0, 1.0, P.CAR)])
    r, k = cast(world, np.array([[0, 0, 3.0]]), np.array([0.0]), np.radians([-15.0]), 50)
    d = 2.0 / math.tan(math.radians(15))  # reaches z = 1 at this horizontal distance
    assert k[0, 0] == P.CAR and r[0, 0] == pytest.approx(d / math.cos(math.radians(15)))


def _reference(world, o, a, e, max_range):
    """Per-ray loop: exact 3-D intersection with every primitive."""
    v = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    best, kind = (o[2] / -v[2], P.GROUND) if v[2] < 0 else (math.inf, -1)
    b = world.boxes
    for i in range(len(b.cx)):
        c, s = math.cos(b.yaw[i]), math.sin(b.yaw[i])
        rot = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        lo = np.array([-b.hx[i], -b.hy[i], b.z0[i]])
        hi = np.array([b.hx[i], b.hy[i], b.z1[i]])
        po = rot @ (o - np.array([b.cx[i], b.cy[i], 0]))
        pv = rot @ v
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - po) / pv, (hi - po) / pv
        t1 = np.where(np.isnan(t1), -np.inf, t1)
        t2 = np.where(np.isnan(t2), np.inf, t2)
        tn, tf = np.minimum(t1, t2).max(), np.maximum(t1, t2).min()
        if tf >= max(tn, 0) and tn > 0 and tn < best:
            best, kind = tn, b.kind[i]
    c = world.cylinders
    for i in range(len(c.cx)):
        d = o[:2] - [c.cx[i], c.cy[i]]
        h = math.hypot(v[0], v[1])
        qa, qb, qc = h * h, d @ v[:2], d @ d - c.r[i] ** 2
        disc = qb * qb - qa * qc
        if disc < 0:
            continue
        t_in, t_out = (-qb - math.sqrt(disc)) / qa, (-qb + math.sqrt(disc)) / qa
        # the ray inside the infinite cylinder over [t_in, t_out]; intersect with the z slab
        with np.errstate(divide="ignore"):
            tz = (
                sorted([(c.z0[i] - o[2]) / v[2], (c.z1[i] - o[2]) / v[2]])
                if v[2]
                else (
                    [-math.inf, math.inf] if c.z0[i] <= o[2] <= c.z1[i] else [math.inf, -math.inf]
                )
            )
        tn, tf = max(t_in, tz[0]), min(t_out, tz[1])
        if tf >= tn and tn > 0 and tn < best:
            best, kind = tn, c.kind[i]
    s = world.spheroids
    for i in range(len(s.cx)):
        k = s.r[i] / s.rz[i]
        po = (o - [s.cx[i], s.cy[i], s.cz[i]]) * [1, 1, k]
        pv = v * [1, 1, k]
        qa, qb, qc = pv @ pv, po @ pv, po @ po - s.r[i] ** 2
        disc = qb * qb - qa * qc
        if disc >= 0:
            t = (-qb - math.sqrt(disc)) / qa
            if 0 < t < best:
                best, kind = t, s.kind[i]
    return (best, kind) if best <= max_range else (math.inf, -1)


def test_matches_per_ray_reference_on_random_scenes():
    rng = np.random.default_rng(3)
    for _ in range(3):
        n = 12
        world = _world(
            boxes=np.column_stack(
                [
                    rng.uniform(-30, 30, (n, 2)),
                    rng.uniform(0.5, 6, (n, 2)),
                    rng.uniform(-3, 3, n),
                    np.zeros(n),
                    rng.uniform(0.5, 15, n),
                    np.full(n, P.BUILDING),
                ]
            ).tolist(),
            cyls=np.column_stack(
                [
                    rng.uniform(-30, 30, (n, 2)),
                    rng.uniform(0.1, 1, n),
                    np.zeros(n),
                    rng.uniform(1, 8, n),
                    np.full(n, P.POLE),
                ]
            ).tolist(),
            sphs=np.column_stack(
                [
                    rng.uniform(-30, 30, (n, 2)),
                    rng.uniform(2, 6, n),
                    rng.uniform(1, 3, n),
                    rng.uniform(0.5, 3, n),
                    np.full(n, P.CANOPY),
                ]
            ).tolist(),
        )
        origin = np.array([0.0, 0.0, 1.8])
        az = rng.uniform(-np.pi, np.pi, 60)
        el = np.radians(np.linspace(-25, 15, 9))
        r, k = cast(world, np.repeat(origin[None], len(az), 0), az, el, 60.0)
        for i in range(len(az)):
            for j in range(len(el)):
                ref_r, ref_k = _reference(world, origin, az[i], el[j], 60.0)
                if math.isinf(ref_r):
                    assert math.isinf(r[i, j])
                else:
                    assert r[i, j] == pytest.approx(ref_r, rel=1e-6, abs=1e-6)
                    assert k[i, j] == ref_k
