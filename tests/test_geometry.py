"""Hand-computable geometry on tiny cities: occlusion, the view cone, range, corners, edges,
the isovist polygon and free fractions of moves.

The central building of ``square_city`` is the square [0.4, 0.6]^2 (``helpers.SQUARE``; the fixture is in conftest.py).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
import shapely
from helpers import digests_per_thread_count, holed_city

from pursuit_env import geometry as geo
from pursuit_env.city import load_city
from pursuit_env.city_arrays import city_arrays


def vis(city, p, gaze, q, fov=45.0, rng=math.inf) -> bool:
    return bool(geo.visible(city, np.array(p), gaze, np.array(q), fov, rng))


def blocked(city, a, b) -> bool:
    return bool(geo.segments_blocked(city, np.array(a), np.array(b)))


# -- occlusion -------------------------------------------------------------------------------
def test_target_behind_a_wall_is_hidden(square_city):
    assert not vis(square_city, (0.1, 0.5), 0.0, (0.9, 0.5))


def test_target_in_front_of_the_wall_is_seen(square_city):
    assert vis(square_city, (0.1, 0.5), 0.0, (0.35, 0.5))


def test_target_seen_past_the_building(square_city):
    # line y = 0.3 runs below the square
    assert vis(square_city, (0.1, 0.3), 0.0, (0.9, 0.3))


def test_observer_and_target_at_same_point_is_visible(square_city):
    assert vis(square_city, (0.2, 0.2), 1.0, (0.2, 0.2))


# -- the cone --------------------------------------------------------------------------------
@pytest.mark.parametrize("fov", [45.0, 90.0, 120.0])
def test_cone_edge_counts_as_inside(square_city, fov):
    half = math.radians(fov) / 2
    p = np.array([0.05, 0.05])
    for sign in (+1, -1):
        q = p + 0.1 * np.array([math.cos(sign * half + 0.3), math.sin(sign * half + 0.3)])
        assert vis(square_city, p, 0.3, q, fov), f"edge at {sign * half}"


@pytest.mark.parametrize("fov", [45.0, 90.0, 120.0])
def test_just_outside_the_cone_is_hidden(square_city, fov):
    half = math.radians(fov) / 2
    p = np.array([0.05, 0.05])
    for sign in (+1, -1):
        ang = 0.3 + sign * (half + 1e-6)
        q = p + 0.1 * np.array([math.cos(ang), math.sin(ang)])
        assert not vis(square_city, p, 0.3, q, fov)
        # and just inside is seen
        ang = 0.3 + sign * (half - 1e-6)
        q = p + 0.1 * np.array([math.cos(ang), math.sin(ang)])
        assert vis(square_city, p, 0.3, q, fov)


def test_target_behind_the_observer_is_hidden(square_city):
    assert not vis(square_city, (0.3, 0.2), 0.0, (0.1, 0.2))
    assert vis(square_city, (0.3, 0.2), math.pi, (0.1, 0.2))


def test_full_circle_sees_everything_unoccluded(square_city):
    for ang in np.linspace(-math.pi, math.pi, 13):
        q = (0.2 + 0.1 * math.cos(ang), 0.2 + 0.1 * math.sin(ang))
        assert vis(square_city, (0.2, 0.2), 0.0, q, fov=360.0)


# -- range -----------------------------------------------------------------------------------
def test_just_in_and_out_of_range(square_city):
    p = (0.1, 0.2)
    assert vis(square_city, p, 0.0, (0.3, 0.2), rng=0.2 + 1e-12)
    assert vis(square_city, p, 0.0, (0.3 - 1e-9, 0.2), rng=0.2)
    assert not vis(square_city, p, 0.0, (0.3 + 1e-9, 0.2), rng=0.2)


# -- corners and edges -----------------------------------------------------------------------
def test_observer_at_corner_looking_along_the_wall(square_city):
    # along the bottom edge y = 0.4, past the far corner (0.6, 0.4)
    assert vis(square_city, (0.4, 0.4), 0.0, (0.9, 0.4))
    # along the left edge x = 0.4, upward
    assert vis(square_city, (0.4, 0.4), math.pi / 2, (0.4, 0.9))


def test_observer_at_corner_looking_into_the_building(square_city):
    assert not vis(square_city, (0.4, 0.4), math.pi / 4, (0.7, 0.7))
    # ... and looking away from it
    assert vis(square_city, (0.4, 0.4), -3 * math.pi / 4, (0.2, 0.2))


def test_segment_along_a_wall_edge_is_free(square_city):
    assert not blocked(square_city, (0.3, 0.4), (0.7, 0.4))  # along the whole bottom edge
    assert not blocked(square_city, (0.45, 0.6), (0.55, 0.6))  # on part of the top edge
    assert not blocked(square_city, (0.6, 0.3), (0.6, 0.7))  # along the right edge


def test_diagonal_corner_to_corner_is_blocked(square_city):
    assert blocked(square_city, (0.4, 0.4), (0.6, 0.6))
    assert blocked(square_city, (0.4, 0.6), (0.6, 0.4))


def test_grazing_a_corner_is_free(square_city):
    # the line x + y = 0.8 touches the square only at its corner (0.4, 0.4)
    assert not blocked(square_city, (0.3, 0.5), (0.5, 0.3))
    # a hair further in, it cuts the corner
    assert blocked(square_city, (0.3 + 1e-6, 0.5 + 1e-6), (0.5 + 1e-6, 0.3 + 1e-6))


def test_segment_ending_inside_is_blocked_and_ending_on_the_wall_is_not(square_city):
    assert blocked(square_city, (0.2, 0.5), (0.45, 0.5))
    assert not blocked(square_city, (0.2, 0.5), (0.4, 0.5))


def test_segment_between_two_buildings_is_free(two_city):
    # passes between the small building (x <= 0.2, y in [0.7, 0.8]) and the square
    assert not blocked(two_city, (0.3, 0.95), (0.3, 0.05))
    assert blocked(two_city, (0.15, 0.95), (0.15, 0.65))


def test_segments_blocked_agrees_with_shapely(two_city):
    rng = np.random.default_rng(7)
    a = rng.uniform(0, 1, size=(400, 2))
    b = rng.uniform(0, 1, size=(400, 2))
    ours = geo.segments_blocked(two_city, a, b)
    segs = shapely.linestrings(np.stack([a, b], axis=1))
    theirs = np.zeros(len(a), dtype=bool)
    for poly in two_city.buildings:
        theirs |= shapely.relate_pattern(segs, poly, "T********")  # interiors intersect
    np.testing.assert_array_equal(ours, theirs)


def test_visible_broadcasts(square_city):
    obs = np.array([[0.1, 0.5], [0.1, 0.3]])
    out = geo.visible(square_city, obs, 0.0, np.array([[0.9, 0.5], [0.9, 0.3]]))
    assert out.tolist() == [False, True]
    grid = geo.visible(square_city, obs[:, None, :], 0.0, np.array([[0.9, 0.5], [0.9, 0.3]]))
    assert grid.shape == (2, 2)
    # (0.1, 0.3) -> (0.9, 0.5) enters the square through its bottom edge at (0.5, 0.4)
    assert grid.tolist() == [[False, False], [False, True]]


def test_in_view_cone_ignores_walls(square_city):
    assert geo.in_view_cone(np.array([0.1, 0.5]), 0.0, np.array([0.9, 0.5]))


def test_ray_distances_hit_the_wall(square_city):
    d = geo.ray_distances(square_city, np.array([0.1, 0.5]), np.array([0.0, math.pi]), 5.0)
    assert d[0] == pytest.approx(0.3)
    assert d[1] == 5.0  # nothing to the west: capped


def test_max_free_fraction_stops_at_the_wall(square_city):
    f = geo.max_free_fraction(square_city, np.array([0.2, 0.5]), np.array([0.6, 0.5]))
    assert f == pytest.approx(0.5, abs=1e-8)
    assert f <= 0.5
    assert geo.max_free_fraction(square_city, np.array([0.2, 0.5]), np.array([0.3, 0.5])) == 1.0


def test_bad_geometry_input_is_rejected(square_city):
    with pytest.raises(ValueError, match="NaN"):
        geo.visible(square_city, np.array([np.nan, 0.5]), 0.0, np.array([0.9, 0.5]))
    with pytest.raises(ValueError, match="shape"):
        geo.segments_blocked(square_city, np.array([0.1, 0.2, 0.3]), np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="fov_deg"):
        geo.visible(square_city, np.array([0.1, 0.5]), 0.0, np.array([0.9, 0.5]), fov_deg=0.0)


# -- isovist ---------------------------------------------------------------------------------
def test_isovist_contains_visible_points_and_excludes_occluded_ones(two_city):
    p, gaze, fov = np.array([0.1, 0.5]), 0.0, 90.0
    poly = geo.isovist(two_city, p, gaze, fov)
    assert poly.is_valid and poly.area > 0
    assert poly.contains(shapely.Point(0.35, 0.5))  # in front of the square
    assert not poly.contains(shapely.Point(0.8, 0.5))  # behind it
    assert poly.contains(shapely.Point(0.8, 0.75))  # above the square's shadow
    assert not poly.contains(shapely.Point(0.1, 0.2))  # outside the cone
    # random points agree with visible() away from the ray-discretised boundary
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1, size=(2000, 2))
    seen = geo.visible(two_city, p, gaze, pts, fov)
    inside = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
    far = shapely.distance(poly.boundary, shapely.points(pts)) > 2e-3
    np.testing.assert_array_equal(seen[far], inside[far])
    assert far.sum() > 1800


def test_isovist_respects_view_range(square_city):
    poly = geo.isovist(square_city, np.array([0.1, 0.2]), 0.0, 45.0, view_range=0.2)
    assert poly.bounds[2] <= 0.1 + 0.2 + 1e-9
    assert poly.contains(shapely.Point(0.25, 0.2))


# -- the nearby-buildings shortcut of the walk's direction scans ------------------------------
@numba.njit
def _near_vs_full(origins: np.ndarray, ends: np.ndarray, r: float, ca) -> tuple[int, int, int]:
    """(disagreements, blocked chords, buildings left out in all) over chords origins -> ends."""
    sel = np.empty(ca.bboxes.shape[0], dtype=np.int64)
    bad = 0
    n_blocked = 0
    left_out = 0
    for i in range(origins.shape[0]):
        x, y = origins[i, 0], origins[i, 1]
        near = geo.nearby_buildings(x, y, r, ca, sel)
        left_out += ca.bboxes.shape[0] - near.n
        full = geo.segment_free(x, y, ends[i, 0], ends[i, 1], ca)
        n_blocked += not full
        bad += geo.segment_free_near(x, y, ends[i, 0], ends[i, 1], near) != full
    return bad, n_blocked, left_out


@pytest.mark.parametrize("name", ["bremen", "two", "holed"])
def test_nearby_buildings_give_the_segment_test_s_booleans(name, two_city):
    """``segment_free_near`` over ``nearby_buildings(x, y, r)`` equals ``segment_free`` for
    1.2e5 chords of length <= r from (x, y): random origins, origins on building vertices and
    edges, chords aimed at vertices (grazing, touching, along walls)."""
    city = {"bremen": load_city("bremen"), "two": two_city, "holed": holed_city()}[name]
    ca = city_arrays(city)
    rng = np.random.default_rng(7)
    r = 0.0583
    e = city.edges
    n = 40_000
    t = rng.uniform(0, 1, n)[:, None]
    on_edges = e[rng.integers(0, len(e), n), :2] * (1 - t) + e[rng.integers(0, len(e), n), 2:] * t
    verts = e[rng.integers(0, len(e), n), :2]
    x0, y0, x1, y1 = city.bounds
    free_pts = rng.uniform([x0, y0], [x1, y1], (n, 2))
    origins = np.concatenate([free_pts, on_edges, verts])
    ang = rng.uniform(0, 2 * np.pi, 3 * n)
    length = r * np.where(rng.uniform(size=3 * n) < 0.5, 1.0, rng.uniform(size=3 * n))
    ends = origins + length[:, None] * np.c_[np.cos(ang), np.sin(ang)]
    # a third of the chords aimed at a vertex within reach instead (touching and grazing)
    aim = e[rng.integers(0, len(e), 3 * n), :2]
    close = np.hypot(*(aim - origins).T) <= r
    pick = close & (rng.uniform(size=3 * n) < 0.5)
    ends[pick] = aim[pick]
    bad, n_blocked, left_out = _near_vs_full(origins, ends, r, ca)
    assert bad == 0
    assert 0 < n_blocked < len(origins)  # both answers occur
    assert left_out > 0  # the shortcut leaves buildings out


# Runs in a fresh interpreter (the thread pool's size is fixed at import): visible() over many
# pairs (several blocks of _VISIBLE_BLOCK) at every thread count from 1 to NUMBA_NUM_THREADS.
_VISIBLE_CHILD = r"""
import hashlib, numba, numpy as np
from pursuit_env import geometry as geo
from pursuit_env.city import load_city
city = load_city("bremen")
rng = np.random.default_rng(4)
n = 5 * geo._VISIBLE_BLOCK + 17
p, q, g = rng.random((n, 2)), rng.random((n, 2)), rng.uniform(-np.pi, np.pi, n)
for th in range(1, numba.config.NUMBA_NUM_THREADS + 1):
    numba.set_num_threads(th)
    v = geo.visible(city, p, g, q, 45.0, 0.5)
    print(th, hashlib.sha256(v.tobytes()).hexdigest())
"""


def test_visible_is_the_kernels_answer_for_any_thread_count() -> None:
    """visible() splits its pairs over numba's threads in blocks: the same booleans as the
    one-call kernel over all pairs, and for 1 to 4 threads."""
    city = load_city("bremen")
    rng = np.random.default_rng(4)
    n = 3 * geo._VISIBLE_BLOCK + 5
    p, q, g = rng.random((n, 2)), rng.random((n, 2)), rng.uniform(-np.pi, np.pi, n)
    got = geo.visible(city, p, g, q, 45.0, 0.5)
    want = geo.visible_kernel(p, g, q, math.cos(math.radians(22.5)), 0.25, city_arrays(city))
    np.testing.assert_array_equal(got, want)
    assert 0 < got.sum() < n
    assert len(set(digests_per_thread_count(_VISIBLE_CHILD))) == 1
