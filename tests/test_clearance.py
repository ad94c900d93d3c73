"""The clearance grid (pursuit_env.clearance): its values are bounds, and the segment test with
the grid gives the brute-force scan's booleans, bit for bit, on random, grazing, touching and
collinear segments in four cities (Bremen, two hand-made ones, one with a hole, one far from
the origin)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from helpers import SQUARE, city_named

from pursuit_env.city import City, load_city
from pursuit_env.city_arrays import city_arrays, clearance_of, scan_only
from pursuit_env.clearance import (
    BLOCKED,
    FREE,
    UNKNOWN,
    clearance_at,
    clearance_grid,
    empty_clearance,
    grid_verdict,
    grid_verdicts,
)
from pursuit_env.geometry import _blocked_kernel


def _segments(city: City, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """6 n segments: from uniform points, points on edges and vertices, of the RRT's length
    (0.05 of the map), random lengths up to the map's size, aimed at vertices (touching,
    grazing), and along edges (collinear, overhanging both ends)."""
    x0, y0, x1, y1 = city.bounds
    size = max(x1 - x0, y1 - y0)
    e = city.edges
    t = rng.uniform(0, 1, (n, 1))
    k = rng.integers(0, len(e), n)
    on_edges = e[k, :2] * (1 - t) + e[k, 2:] * t
    verts = e[rng.integers(0, len(e), n), :2]
    uniform = rng.uniform([x0, y0], [x1, y1], (n, 2))
    origins = np.concatenate([uniform, on_edges, verts, uniform, on_edges, uniform])
    m = len(origins)
    ang = rng.uniform(0, 2 * np.pi, m)
    length = size * np.where(rng.uniform(size=m) < 0.5, 0.05, rng.uniform(0.0, 1.0, m))
    ends = origins + length[:, None] * np.c_[np.cos(ang), np.sin(ang)]
    aim = e[rng.integers(0, len(e), m), :2]  # a third aimed at a vertex
    pick = rng.uniform(size=m) < 1 / 3
    ends[pick] = aim[pick]
    # the last n: along an edge, from before its start to past its end (collinear)
    k = rng.integers(0, len(e), n)
    d = e[k, 2:] - e[k, :2]
    s0 = rng.uniform(-0.5, 0.5, (n, 1))
    s1 = rng.uniform(0.5, 1.5, (n, 1))
    origins[-n:] = e[k, :2] + s0 * d
    ends[-n:] = e[k, :2] + s1 * d
    return np.ascontiguousarray(origins), np.ascontiguousarray(ends)


@pytest.mark.parametrize("name", ["bremen", "two", "holed", "far"])
def test_the_grid_gives_the_scan_s_booleans(name, two_city):
    """1.2e5 segments per city: the segment test with the grid equals the scan of every
    building alone, and the grid answers a share of them both ways."""
    city = city_named(name, two_city)
    ca = city_arrays(city)
    a, b = _segments(city, np.random.default_rng(3), 20_000)
    with_grid = _blocked_kernel(a, b, ca)
    scan = _blocked_kernel(a, b, scan_only(ca))
    assert np.array_equal(with_grid, scan)
    verdict = grid_verdicts(a, b, ca.clear, ca.frame)
    assert (verdict[verdict != UNKNOWN] == np.where(scan, BLOCKED, FREE)[verdict != UNKNOWN]).all()
    assert (verdict == FREE).sum() > 100 and (verdict == BLOCKED).sum() > 100
    assert 0 < scan.sum() < len(scan)


@pytest.mark.parametrize("name", ["bremen", "holed", "far"])
def test_grid_values_bound_the_distance_to_every_edge(name, two_city):
    """At random points, a positive value is free with no edge nearer than the value, a
    negative one strictly inside a building at least |value| from every edge (shapely)."""
    city = city_named(name, two_city)
    clear, frame = clearance_of(city)
    rng = np.random.default_rng(5)
    x0, y0, x1, y1 = city.bounds
    pts = rng.uniform([x0, y0], [x1, y1], (20_000, 2))
    v = np.array([clearance_at(x, y, clear, frame) for x, y in pts])
    rings = shapely.union_all(
        [shapely.LinearRing(r.coords) for p in city.buildings for r in (p.exterior, *p.interiors)]
    )
    dist = shapely.distance(rings, shapely.points(pts))
    inside = city.in_building(pts)
    assert (v > 0).sum() > 1000 and (v < 0).sum() > 1000
    assert not inside[v > 0].any() and inside[v < 0].all()
    assert (np.abs(v) <= dist).all()


def test_grid_values_on_the_square_city_by_hand(square_city):
    """The square [0.4, 0.6]^2 in the unit square, 256 cells of 1/256: the cell at the origin
    has its centre (1/512, 1/512) at distance sqrt(2) (0.4 - 1/512) from the corner (0.4, 0.4),
    less the half-diagonal sqrt(2) / 512; the cell at the square's centre lies 0.1 - 1/512 deep
    (less its half-diagonal); a cell on the wall has no bound."""
    clear, frame = clearance_of(square_city)
    assert clear.shape == (256, 256)
    h = 1 / 256
    corner = math.sqrt(2) * (0.4 - h / 2) - math.sqrt(2) * h / 2
    assert clearance_at(0.001, 0.001, clear, frame) == pytest.approx(corner, abs=1e-6)
    assert clearance_at(0.5001, 0.5001, clear, frame) == pytest.approx(
        -(0.1 - h / 2 - math.sqrt(2) * h / 2), abs=1e-6
    )
    assert clearance_at(0.4, 0.5, clear, frame) == 0.0
    assert clearance_at(-0.1, 0.5, clear, frame) == 0.0  # outside the grid
    assert clearance_at(math.nan, 0.5, clear, frame) == 0.0
    assert SQUARE.contains(shapely.Point(0.5001, 0.5001))


def test_verdicts_by_hand(square_city):
    clear, frame = clearance_of(square_city)
    assert grid_verdict(0.1, 0.1, 0.2, 0.1, clear, frame) == FREE  # far from the square
    assert grid_verdict(0.1, 0.1, 0.5, 0.5, clear, frame) == BLOCKED  # ends inside it
    # through it: the ends' discs do not cover it; its midpoint (0.5, 0.5) lies inside
    assert grid_verdict(0.3, 0.5, 0.7, 0.5, clear, frame) == BLOCKED
    # 0.1 below it, 0.8 long: too long for the ends' discs (radius ~0.2 at x = 0.1, 0.9);
    # eighths of 0.1 whose ends are >= 0.1 - (half-diagonal 0.0028) from the square: free
    assert grid_verdict(0.1, 0.3, 0.9, 0.3, clear, frame) == FREE
    # the same 0.003 below it: pieces 0.1 long, values < 0.003 under the square: the scan
    assert grid_verdict(0.1, 0.397, 0.9, 0.397, clear, frame) == UNKNOWN
    # 0.02 below it, 0.24 long: the points under it have the value of their cell (centre
    # 0.01914 from the wall, less the half-diagonal 0.00276: 0.01638), so only eighths
    # (0.03 < 2 x 0.01638) are covered: free after three halvings
    assert grid_verdict(0.38, 0.38, 0.62, 0.38, clear, frame) == FREE
    # along its wall: the points on the wall have no bound
    assert grid_verdict(0.45, 0.4, 0.55, 0.4, clear, frame) == UNKNOWN
    # from far away into it: the first point it halves to, (0.4125, 0.5), lies inside
    assert grid_verdict(0.1, 0.5, 0.725, 0.5, clear, frame) == BLOCKED
    none, frame0 = empty_clearance()
    assert grid_verdict(0.1, 0.1, 0.2, 0.1, none, frame0) == UNKNOWN


def test_no_edges_leave_everything_free():
    """(A City needs buildings; the grid alone does not.)"""
    clear, frame = clearance_grid(np.zeros((0, 4)), np.zeros(1, dtype=np.int64), (0, 0, 2, 1))
    assert clear.shape == (128, 256)
    assert np.isinf(clear).all() and (clear > 0).all()
    assert grid_verdict(0.0, 0.0, 1.0, 1.0, clear, frame) == FREE


def test_the_grid_is_small_and_read_only():
    clear, frame = clearance_of(load_city("bremen"))
    assert clear.nbytes + frame.nbytes < 10 * 2**20
    assert not clear.flags.writeable and not frame.flags.writeable


def test_bad_cells_are_rejected():
    town = load_city("bremen")
    with pytest.raises(ValueError, match="cells"):
        clearance_grid(town.edges, town.building_edge_start, town.bounds, cells=0)
