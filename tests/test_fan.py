"""The walk's chord fan (planners.paths.fan): its verdicts are the exact chord test's booleans,
bit for bit, from random points, points beside walls and corners, and points on them, in the
directions of the walk's scans, aimed at corners with tiny offsets, and along the bisections
the walk makes; and it decides most chords without the exact test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import city_named
from shapely.geometry import box

from planners.paths.fan import BLOCKED, FREE, UNKNOWN, chord_checks
from pursuit_env.city import City, load_city
from pursuit_env.city_arrays import city_arrays
from pursuit_env.geometry import points_status

WALK_SPEED = 0.0583  # the walk's chord length on the unit map (the planner's default speed)


def _standpoints(city: City, rng: np.random.Generator, n: int) -> np.ndarray:
    """Free points: uniform ones, and points beside edges and corners at distances 1e-2 to 1e-12
    of the map's size (both sides, the free ones kept), and on edges."""
    x0, y0, x1, y1 = city.bounds
    size = max(x1 - x0, y1 - y0)
    e = city.edges
    uniform = rng.uniform([x0, y0], [x1, y1], (n, 2))
    k = rng.integers(0, len(e), n)
    t = rng.uniform(0, 1, (n, 1))
    on_edge = e[k, :2] * (1 - t) + e[k, 2:] * t
    d = e[k, 2:] - e[k, :2]
    normal = np.c_[-d[:, 1], d[:, 0]] / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)[:, None]
    dist = size * 10.0 ** rng.uniform(-12, -2, (n, 1))
    side = rng.choice([-1.0, 1.0], (n, 1))
    beside = on_edge + side * dist * normal
    corner = e[rng.integers(0, len(e), n), :2]
    ang = rng.uniform(0, 2 * np.pi, n)
    by_corner = (
        corner + size * 10.0 ** rng.uniform(-12, -2, (n, 1)) * np.c_[np.cos(ang), np.sin(ang)]
    )
    pts = np.concatenate([uniform, beside, by_corner, on_edge[: n // 10]])
    ca = city_arrays(city)
    status = points_status(pts, np.asarray(city.bounds, dtype=np.float64), ca)
    return np.ascontiguousarray(pts[status == 0])


def _directions(city: City, pts: np.ndarray, speed: float, rng: np.random.Generator) -> np.ndarray:
    """Per point: the 72 scan directions from a random start, random ones, and directions at
    the city's corners within reach, offset by +-1e-15 to +-1e-3 radians."""
    v = city.edges[:, :2]
    rows = []
    for x, y in pts:
        scan = rng.uniform(0, 2 * np.pi) + np.arange(72) * (2 * np.pi / 72)
        d = np.hypot(v[:, 0] - x, v[:, 1] - y)
        near = v[(d < 1.2 * speed) & (d > 0)]
        aim = np.arctan2(near[:, 1] - y, near[:, 0] - x)
        aim = np.resize(aim, 16) if len(aim) else rng.uniform(-np.pi, np.pi, 16)
        offsets = rng.choice([-1.0, 1.0], 16) * 10.0 ** rng.uniform(-15, -3, 16)
        rows.append(np.concatenate([scan, rng.uniform(-10, 10, 40), aim + offsets, aim]))
    return np.ascontiguousarray(np.array(rows))


def _aimed_at_walls(city: City, pts: np.ndarray, speed: float, rng: np.random.Generator):
    """Per point: directions whose chord passes a corner within 1e-12 to 1e-7 radians, and
    whose chord's end lands on a wall's line within as little (16 + 16)."""
    e = city.edges
    rows = []
    for x, y in pts:
        c = e[:, :2]
        d = np.hypot(c[:, 0] - x, c[:, 1] - y)
        aim = np.arctan2(c[:, 1] - y, c[:, 0] - x)[(d < speed) & (d > 0)]
        de = e[:, 2:] - e[:, :2]
        le = np.hypot(de[:, 0], de[:, 1])
        h = ((e[:, 0] - x) * de[:, 1] - (e[:, 1] - y) * de[:, 0]) / le
        nu = np.where(h > 0, np.arctan2(-de[:, 0], de[:, 1]), np.arctan2(de[:, 0], -de[:, 1]))
        ok = np.abs(h) < speed
        land = np.concatenate(
            [nu[ok] + np.arccos(np.abs(h[ok]) / speed), nu[ok] - np.arccos(np.abs(h[ok]) / speed)]
        )
        aim = np.resize(aim, 16) if len(aim) else rng.uniform(-np.pi, np.pi, 16)
        land = np.resize(land, 16) if len(land) else rng.uniform(-np.pi, np.pi, 16)
        both = np.concatenate([aim, land])
        rows.append(both + rng.choice([-1.0, 1.0], 32) * 10.0 ** rng.uniform(-12, -7, 32))
    return np.ascontiguousarray(np.array(rows))


_TOL_MARGIN = 1e-10  # a core's margin above the segment test's tolerances (planners.paths.fan)


def _l1(v: np.ndarray) -> np.ndarray:
    return np.abs(v[:, 0]) + np.abs(v[:, 1])


def _cross(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _point_segment(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / np.maximum(dx * dx + dy * dy, 1e-300), 0, 1)
    return np.hypot(ax + t * dx - px, ay + t * dy - py)


def _chord_to_edges(x, y, px, py, e):
    """The distance from the chord (x, y)-(px, py) to each edge of ``e`` (0 where they cross),
    and each edge's four orientation distances (c and e from the chord's line, the chord's
    ends from the edge's line), signed."""
    cx, cy, ex, ey = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
    lc = np.hypot(px - x, py - y)
    le = np.hypot(ex - cx, ey - cy)
    o = np.stack(
        [
            _cross(x, y, px, py, cx, cy) / lc,
            _cross(x, y, px, py, ex, ey) / lc,
            _cross(cx, cy, ex, ey, x, y) / le,
            _cross(cx, cy, ex, ey, px, py) / le,
        ]
    )
    crossing = (np.sign(o[0]) * np.sign(o[1]) < 0) & (np.sign(o[2]) * np.sign(o[3]) < 0)
    d = np.minimum.reduce(
        [
            _point_segment(cx, cy, x, y, px, py),
            _point_segment(ex, ey, x, y, px, py),
            _point_segment(x, y, cx, cy, ex, ey),
            _point_segment(px, py, cx, cy, ex, ey),
        ]
    )
    return np.where(crossing, 0.0, d), o


def _bisections(
    pts: np.ndarray, angs: np.ndarray, ok: np.ndarray, speed: float, bounds, ca
) -> np.ndarray:
    """The 20 midpoints of the walk's bisection between the first blocked scan direction
    followed by a free one, per point (the scan's first direction where there is none)."""
    rows = []
    for i in range(len(pts)):
        lo = hi = angs[i, 0]
        for j in range(71):
            if not ok[i, j] and ok[i, j + 1]:
                lo, hi = angs[i, j], angs[i, j + 1]
                break
        mids = []
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            mids.append(mid)
            free = chord_checks(pts[i : i + 1], np.array([[mid]]), speed, bounds, ca)[3][0, 0]
            lo, hi = (lo, mid) if free else (mid, hi)
        rows.append(mids)
    return np.ascontiguousarray(np.array(rows))


def _scene(city: City, seed: int, n: int):
    """The city, the walk's chord length on it, its bounds and arrays, about 3 n free
    standpoints (:func:`_standpoints`) and the generator that drew them, to draw on."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = city.bounds
    speed = WALK_SPEED * max(x1 - x0, y1 - y0)
    bounds = np.asarray(city.bounds, dtype=np.float64)
    return city, speed, bounds, city_arrays(city), _standpoints(city, rng, n), rng


@pytest.mark.parametrize("name", ["bremen", "two", "holed", "far", "big"])
def test_the_fan_gives_the_exact_test_s_booleans(name, two_city):
    city, speed, bounds, ca, pts, rng = _scene(city_named(name, two_city), 7, 400)
    angs = _directions(city, pts, speed, rng)
    n_arcs, verdict, ok, exact = chord_checks(pts, angs, speed, bounds, ca)
    assert np.array_equal(ok, exact)
    decided = verdict != UNKNOWN
    assert np.array_equal(verdict[decided] == FREE, exact[decided])
    assert (verdict == FREE).any() and (verdict == BLOCKED).any()
    # the walk's bisections, where the directions come within 1e-7 radians of a wall
    few = np.flatnonzero(n_arcs >= 0)[:150]
    mids = _bisections(pts[few], angs[few], exact[few], speed, bounds, ca)
    _, verdict_b, ok_b, exact_b = chord_checks(pts[few], mids, speed, bounds, ca)
    assert np.array_equal(ok_b, exact_b)
    decided = verdict_b != UNKNOWN
    assert np.array_equal(verdict_b[decided] == FREE, exact_b[decided])


@pytest.mark.parametrize("name", ["bremen", "holed", "far", "big"])
def test_the_fan_s_verdicts_keep_their_margins(name, two_city):
    """Its contract, with margins: a chord it calls free stays farther than delta from every
    edge, and one it calls blocked crosses an edge with all four orientation distances at
    least 2 delta, and at least 2e-10 times the chord's and the edge's lengths and the corner's
    distance (50 times the segment test's tolerances); on chords that pass corners and end on
    walls' lines by 1e-12 to 1e-7."""
    city, speed, bounds, ca, pts, rng = _scene(city_named(name, two_city), 11, 100)
    angs = _aimed_at_walls(city, pts, speed, rng)
    n_arcs, verdict, ok, exact = chord_checks(pts, angs, speed, bounds, ca)
    assert np.array_equal(ok, exact)
    e = city.edges
    checked = 0
    for i in np.flatnonzero(n_arcs >= 0):
        x, y = pts[i]
        delta = 1e-10 * (1.0 + abs(x) + abs(y))
        for j in range(angs.shape[1]):
            if verdict[i, j] == UNKNOWN:
                continue
            px, py = x + speed * math.cos(angs[i, j]), y + speed * math.sin(angs[i, j])
            dist, o = _chord_to_edges(x, y, px, py, e)
            if verdict[i, j] == FREE:
                assert dist.min() > delta * (1 - 1e-6)
            else:
                margin = np.maximum(
                    delta, _TOL_MARGIN * (speed + _l1(e[:, 2:] - e[:, :2]) + _l1(e[:, :2] - (x, y)))
                )
                assert ((dist == 0) & (np.abs(o).min(axis=0) >= 2 * margin * (1 - 1e-6))).any()
            checked += 1
    assert checked > 1000


def test_the_fan_decides_most_chords_alone():
    """From uniform free points of Bremen, the arcs decide at least 90% of the scan's chords
    (a fan that decided none would still give the right booleans, through the exact test)."""
    city = load_city("bremen")
    rng = np.random.default_rng(3)
    bounds = np.asarray(city.bounds, dtype=np.float64)
    ca = city_arrays(city)
    pts = rng.uniform(0, 1, (600, 2))
    pts = np.ascontiguousarray(pts[points_status(pts, bounds, ca) == 0])
    pts = pts[np.all((pts > 0.07) & (pts < 0.93), axis=1)]  # chords inside the bounds
    angs = np.ascontiguousarray(np.tile(np.arange(72) * (2 * np.pi / 72), (len(pts), 1)))
    n_arcs, verdict, _, exact = chord_checks(
        np.ascontiguousarray(pts), angs, WALK_SPEED, bounds, ca
    )
    assert (n_arcs >= 0).all()
    assert (verdict != UNKNOWN).mean() >= 0.9
    assert (verdict == BLOCKED).sum() > 0.5 * (~exact).sum()


def test_the_fan_by_hand(square_city):
    """From (0.3, 0.5), chords of length 0.2 against the building [0.4, 0.6]^2: east and at
    40 degrees they enter it (blocked, by a proper crossing), west and at 50 degrees they pass
    (free), at 45 degrees the chord grazes the corner (0.4, 0.6) and only the exact test
    decides; one point on a wall and one inside the building get no fan."""
    bounds = np.asarray(square_city.bounds, dtype=np.float64)
    ca = city_arrays(square_city)
    deg = math.pi / 180
    angs = np.array([[0.0, 40 * deg, math.pi, 50 * deg, 45 * deg]])
    n_arcs, verdict, ok, exact = chord_checks(np.array([[0.3, 0.5]]), angs, 0.2, bounds, ca)
    assert n_arcs[0] >= 2  # the west wall and the north wall within reach
    assert verdict[0].tolist() == [BLOCKED, BLOCKED, FREE, FREE, UNKNOWN]
    assert ok[0].tolist() == exact[0].tolist() == [False, False, True, True, True]
    n_arcs, _, ok, exact = chord_checks(
        np.array([[0.4, 0.5], [0.5, 0.5]]), angs[[0, 0]], 0.2, bounds, ca
    )
    assert n_arcs.tolist() == [-1, -1]
    assert np.array_equal(ok, exact)


def test_a_long_wall_beside_the_origin():
    """Where the chords and the walls are long and the coordinates small (a city in metres
    around its centre), the segment test's tolerances pass 1e-10: chords that end on a 10 km
    wall's line within 1e-14 to 1e-6 rad still get the exact test's booleans (a core of margin
    1e-10 alone called seven of them blocked that the test calls touching, hence free)."""
    city = City(
        name="wide",
        buildings=(box(-5000.0, 10.0, 5000.0, 30.0), box(-200.0, -400.0, -100.0, -5.0)),
        landmarks={"A": (0.0, 0.0), "B": (0.0, -1000.0)},
        bounds=(-5000.0, -5000.0, 5000.0, 5000.0),
    )
    rng = np.random.default_rng(0)
    speed = 583.0
    pts = np.ascontiguousarray(np.c_[rng.uniform(-50, 50, 400), rng.uniform(-50, 9.0, 400)])
    land = np.arccos((10.0 - pts[:, 1]) / speed)[:, None]  # the chord's end on y = 10
    offsets = rng.choice([-1.0, 1.0], (400, 40)) * 10.0 ** rng.uniform(-14, -6, (400, 40))
    angs = np.ascontiguousarray(0.5 * np.pi + np.c_[land, -land].repeat(20, axis=1) + offsets)
    bounds = np.asarray(city.bounds, dtype=np.float64)
    n_arcs, verdict, ok, exact = chord_checks(pts, angs, speed, bounds, city_arrays(city))
    assert (n_arcs >= 0).all()
    assert np.array_equal(ok, exact)
    decided = verdict != UNKNOWN
    assert np.array_equal(verdict[decided] == FREE, exact[decided])
    assert (verdict == BLOCKED).sum() > 1000 and (verdict == FREE).sum() > 1000
