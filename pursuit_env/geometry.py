"""Exact, vectorized geometry on a :class:`~pursuit_env.city.City`: segments against buildings,
the paper's isovist (field-of-view cone blocked by buildings) and ray casting.

Everything here is pure: arrays in, arrays out.  The inner loops are compiled with numba
(``cache=True``, so the compile cost is paid once per machine); the public functions broadcast
their inputs with numpy and hand flat float64 arrays to the kernels.

Definitions (all exact up to a relative tolerance ``EPS`` on orientation tests):

* A segment is **blocked** when some point of it lies strictly inside a building.  Touching a
  building's boundary (running along a wall, grazing a corner, starting at a corner) is not
  blocked.  This is the rule for line of sight and for agent motion alike.
* The runner at ``q`` is **visible** from an observer at ``p`` gazing at angle ``theta`` when
  ``|q - p| <= view_range``, the angle between ``q - p`` and the gaze is ``<= fov/2`` (the
  cone's edge counts as inside; ``q == p`` counts as visible) and the segment ``p q`` is not
  blocked.

The segment test on a city's bundled arrays (:func:`segment_blocked`, :func:`segment_free`, and
through them the line of sight) asks the city's clearance grid first
(:mod:`pursuit_env.clearance`), which answers most segments from their ends alone, with the same
booleans as the scan of the buildings; :func:`any_blocked` is that scan.

The compiled kernels for other compiled code take a city's arrays bundled, as one
:class:`~pursuit_env.city_arrays.CityArrays` (``ca``), except the lowest-level tests
(:func:`any_blocked`, :func:`point_strictly_inside`, :func:`free_fraction_bisect`), which take
the arrays themselves; so do the kernels behind the vectorized functions.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
import shapely

from pursuit_env.city import City
from pursuit_env.city_arrays import CityArrays, city_arrays, with_scratch
from pursuit_env.clearance import BLOCKED, grid_verdict
from pursuit_env.kernel_cache import LEAF
from pursuit_env.threads import run_blocks

__all__ = [
    "EPS",
    "segments_blocked",
    "in_view_cone",
    "visible",
    "ray_distances",
    "isovist",
    "max_free_fraction",
    # compiled kernels (numba, scalar arguments) for other compiled code
    "any_blocked",
    "point_strictly_inside",
    "visible_kernel",
    "visible_pair",
    "visible_rows",
    "free_fraction_bisect",
    "sort_prefix",
    # compiled kernels on a city's CityArrays (numba; points_status is callable from Python)
    "Nearby",
    "in_box",
    "nearby_buildings",
    "point_free",
    "points_status",
    "segment_blocked",
    "segment_free",
    "segment_free_near",
]

EPS = 1e-12  # relative tolerance of the orientation (cross product) tests
_NEAR = 1e-9  # relative margin of the segment test's edge pre-filter (>> the EPS tolerances)


# -- compiled kernels ------------------------------------------------------------------------
# ``any_blocked``, ``point_strictly_inside``, ``visible_kernel``, ``visible_pair`` and
# ``free_fraction_bisect`` are public for other compiled code (the env's step, the path
# kernels): call them from numba functions only.
@numba.njit(cache=True, inline="always")
def _cross(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@numba.njit(**LEAF)
def sort_prefix(a: np.ndarray, n: int) -> None:
    """Sort ``a[:n]`` ascending in place (insertion sort: the scratch arrays of the segment
    tests hold a handful of values; no allocation, and no quicksort to compile).  For values
    without NaN the result is the one of ``a[:n].sort()``."""
    for i in range(1, n):
        v = a[i]
        j = i - 1
        while j >= 0 and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


@numba.njit(**LEAF)
def point_strictly_inside(px: float, py: float, edges: np.ndarray, e0: int, e1: int) -> bool:
    """Even-odd ray casting over edges[e0:e1]; points on the boundary are not inside."""
    inside = False
    for e in range(e0, e1):
        x0, y0, x1, y1 = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        # on the boundary?  (the cheap range tests first; the same boolean)
        if (
            min(x0, x1) - EPS <= px <= max(x0, x1) + EPS
            and min(y0, y1) - EPS <= py <= max(y0, y1) + EPS
        ):
            cr = _cross(x0, y0, x1, y1, px, py)
            scale = abs(x1 - x0) + abs(y1 - y0)
            if abs(cr) <= EPS * scale * (scale + abs(px - x0) + abs(py - y0)):
                return False
        if (y0 > py) != (y1 > py):
            xint = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
            if px < xint:
                inside = not inside
    return inside


@numba.njit(**LEAF)
def _segment_blocked_by(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    edges: np.ndarray,
    e0: int,
    e1: int,
    touches: np.ndarray,
) -> bool:
    """Does segment a-b contain a point strictly inside the polygon whose edges are edges[e0:e1]?

    Proper crossings decide at once.  Otherwise the polygon's vertices lying on the open segment
    split it into pieces that are each entirely inside or outside (or on the boundary); the
    midpoint of each piece decides.
    """
    dx, dy = bx - ax, by - ay
    seg_len = abs(dx) + abs(dy)
    n_touch = 0
    # Pre-filter: an edge whose bounding box is farther than `near` from the segment's can
    # neither cross it nor have a vertex within the tolerances below of it (they are below
    # 1e-11 x the sum of the coordinates' magnitudes; `near` is 1e-9 x that sum): skip it.
    mag = abs(ax) + abs(ay) + abs(bx) + abs(by)
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    # The midpoint test that decides when no vertex touches the open segment, fused into this
    # pass: the same arithmetic as point_strictly_inside(mx, my, edges, e0, e1), hence the
    # same boolean (m_on: the midpoint is on the boundary; m_in: the ray-casting parity).
    mx, my = ax + 0.5 * dx, ay + 0.5 * dy
    m_on = False
    m_in = False
    for e in range(e0, e1):
        cx, cy, ex, ey = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        if not m_on:
            if (
                min(cx, ex) - EPS <= mx <= max(cx, ex) + EPS
                and min(cy, ey) - EPS <= my <= max(cy, ey) + EPS
            ):
                mcr = _cross(cx, cy, ex, ey, mx, my)
                mscale = abs(ex - cx) + abs(ey - cy)
                if abs(mcr) <= EPS * mscale * (mscale + abs(mx - cx) + abs(my - cy)):
                    m_on = True
            if (cy > my) != (ey > my):
                xint = cx + (my - cy) * (ex - cx) / (ey - cy)
                if mx < xint:
                    m_in = not m_in
        near = _NEAR * (1.0 + mag + abs(cx) + abs(cy) + abs(ex) + abs(ey))
        if (
            max(cx, ex) < lox - near
            or min(cx, ex) > hix + near
            or max(cy, ey) < loy - near
            or min(cy, ey) > hiy + near
        ):
            continue
        edge_len = abs(ex - cx) + abs(ey - cy)
        tol_ab = EPS * seg_len * (seg_len + edge_len + abs(cx - ax) + abs(cy - ay))
        tol_ce = EPS * edge_len * (seg_len + edge_len + abs(cx - ax) + abs(cy - ay))
        d1 = _cross(ax, ay, bx, by, cx, cy)
        d2 = _cross(ax, ay, bx, by, ex, ey)
        d3 = _cross(cx, cy, ex, ey, ax, ay)
        d4 = _cross(cx, cy, ex, ey, bx, by)
        s1 = 0 if abs(d1) <= tol_ab else (1 if d1 > 0 else -1)
        s2 = 0 if abs(d2) <= tol_ab else (1 if d2 > 0 else -1)
        s3 = 0 if abs(d3) <= tol_ce else (1 if d3 > 0 else -1)
        s4 = 0 if abs(d4) <= tol_ce else (1 if d4 > 0 else -1)
        if s1 * s2 < 0 and s3 * s4 < 0:
            return True
        if s1 == 0 and seg_len > 0.0:
            # vertex c lies on the line of a-b: record its parameter if on the open segment
            t = ((cx - ax) * dx + (cy - ay) * dy) / (dx * dx + dy * dy)
            if 0.0 < t < 1.0:
                touches[n_touch] = t
                n_touch += 1
    if n_touch == 0:
        return m_in and not m_on
    sort_prefix(touches, n_touch)
    prev = 0.0
    for i in range(n_touch + 1):
        nxt = touches[i] if i < n_touch else 1.0
        if nxt - prev > 1e-12:
            tm = 0.5 * (prev + nxt)
            if point_strictly_inside(ax + tm * dx, ay + tm * dy, edges, e0, e1):
                return True
        prev = nxt
    return False


@numba.njit(**LEAF)
def any_blocked(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> bool:
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    for k in range(bboxes.shape[0]):
        if bboxes[k, 0] >= hix or bboxes[k, 2] <= lox or bboxes[k, 1] >= hiy or bboxes[k, 3] <= loy:
            continue
        if _segment_blocked_by(ax, ay, bx, by, edges, starts[k], starts[k + 1], touches):
            return True
    return False


# -- point and segment tests on a city's bundled arrays ---------------------------------------
# ``ca`` is the city's :class:`~pursuit_env.city_arrays.CityArrays`; ``bounds`` = float64
# (x0, y0, x1, y1).
@numba.njit(**LEAF)
def segment_blocked(ax: float, ay: float, bx: float, by: float, ca: CityArrays) -> bool:
    """:func:`any_blocked` on ``ca``: does the segment a-b have a point strictly inside a
    building?  The clearance grid answers first where it can (the same boolean,
    :mod:`pursuit_env.clearance`)."""
    verdict = grid_verdict(ax, ay, bx, by, ca.clear, ca.frame)
    if verdict >= 0:
        return verdict == BLOCKED
    return any_blocked(ax, ay, bx, by, ca.edges, ca.starts, ca.bboxes, ca.touches)


@numba.njit(**LEAF)
def segment_free(ax: float, ay: float, bx: float, by: float, ca: CityArrays) -> bool:
    """Exact: the segment a-b has no point strictly inside a building (:func:`segment_blocked`
    negated)."""
    return not segment_blocked(ax, ay, bx, by, ca)


class Nearby(NamedTuple):
    """The buildings of ``ca`` near one point, for many segment tests from it: their indices
    ``sel[:n]`` (in the city's order), as :func:`nearby_buildings` fills them."""

    ca: CityArrays
    sel: np.ndarray
    n: int


@numba.njit(cache=True)
def nearby_buildings(x: float, y: float, r: float, ca: CityArrays, sel: np.ndarray) -> Nearby:
    """The buildings whose bounding box meets the closed square of half-side ``r`` around
    (x, y), written into ``sel`` (length >= the number of buildings), as a :class:`Nearby`.

    Contract: for every segment whose both ends lie in that square (as computed in floating
    point), :func:`segment_free_near` on the result gives the boolean of :func:`segment_free`,
    bit for bit: a building left out has a box that :func:`any_blocked`'s own box test skips
    for such a segment, and the buildings kept are tested in the same order by the same test.
    """
    lox, hix, loy, hiy = x - r, x + r, y - r, y + r
    bboxes = ca.bboxes
    n = 0
    for k in range(bboxes.shape[0]):
        if bboxes[k, 0] >= hix or bboxes[k, 2] <= lox or bboxes[k, 1] >= hiy or bboxes[k, 3] <= loy:
            continue
        sel[n] = k
        n += 1
    return Nearby(ca, sel, n)


@numba.njit(**LEAF)
def segment_free_near(ax: float, ay: float, bx: float, by: float, near: Nearby) -> bool:
    """:func:`segment_free` over the buildings of ``near`` only: the same boolean for any
    segment inside the square ``near`` was made for (:func:`nearby_buildings`).  It does not
    consult the clearance grid: its chords start beside a wall, where the grid rarely answers,
    and the look-ups made the walk slower (results/README.md)."""
    ca, sel = near.ca, near.sel
    edges, starts, bboxes, touches = ca.edges, ca.starts, ca.bboxes, ca.touches
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    for q in range(near.n):
        k = sel[q]
        if bboxes[k, 0] >= hix or bboxes[k, 2] <= lox or bboxes[k, 1] >= hiy or bboxes[k, 3] <= loy:
            continue
        if _segment_blocked_by(ax, ay, bx, by, edges, starts[k], starts[k + 1], touches):
            return False
    return True


@numba.njit(**LEAF)
def in_box(x: float, y: float, bounds: np.ndarray) -> bool:
    """(x, y) is inside the closed box ``bounds``."""
    return bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]


@numba.njit(**LEAF)
def point_free(x: float, y: float, bounds: np.ndarray, ca: CityArrays) -> bool:
    """Inside the closed bounds and not strictly inside a building."""
    if not in_box(x, y, bounds):
        return False
    bboxes, starts = ca.bboxes, ca.starts
    for k in range(bboxes.shape[0]):
        inside_box = bboxes[k, 0] < x < bboxes[k, 2] and bboxes[k, 1] < y < bboxes[k, 3]
        if inside_box and point_strictly_inside(x, y, ca.edges, starts[k], starts[k + 1]):
            return False
    return True


@numba.njit(cache=True)
def points_status(pts: np.ndarray, bounds: np.ndarray, ca: CityArrays) -> np.ndarray:
    """Per point: 0 free, 1 outside the bounds, 2 strictly inside a building."""
    out = np.zeros(pts.shape[0], dtype=np.int8)
    for i in range(pts.shape[0]):
        x, y = pts[i, 0], pts[i, 1]
        if not in_box(x, y, bounds):
            out[i] = 1
        elif not point_free(x, y, bounds, ca):
            out[i] = 2
    return out


@numba.njit(cache=True)
def _blocked_kernel(a: np.ndarray, b: np.ndarray, ca: CityArrays) -> np.ndarray:
    n = a.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        out[i] = segment_blocked(a[i, 0], a[i, 1], b[i, 0], b[i, 1], ca)
    return out


@numba.njit(**LEAF)
def visible_pair(
    ox: float,
    oy: float,
    gaze: float,
    tx: float,
    ty: float,
    cos_half_fov: float,
    range2: float,
    ca: CityArrays,
) -> bool:
    """The visibility rule for one observer at (ox, oy) gazing at ``gaze`` and one target
    (through the buildings of ``ca``, whose scratch it uses); :func:`visible_kernel` and the
    env's step call it."""
    dx = tx - ox
    dy = ty - oy
    d2 = dx * dx + dy * dy
    if d2 > range2:
        return False
    if d2 > 0.0:
        # cone test first (cheap), then the exact line-of-sight test
        cosang = (dx * math.cos(gaze) + dy * math.sin(gaze)) / math.sqrt(d2)
        if cosang < cos_half_fov - 1e-12:
            return False
        if segment_blocked(ox, oy, tx, ty, ca):
            return False
    return True


@numba.njit(cache=True)
def visible_kernel(
    obs: np.ndarray,
    gaze: np.ndarray,
    tgt: np.ndarray,
    cos_half_fov: float,
    range2: float,
    ca: CityArrays,
) -> np.ndarray:
    out = np.zeros(obs.shape[0], dtype=np.bool_)
    visible_rows(obs, gaze, tgt, cos_half_fov, range2, ca, 0, obs.shape[0], out)
    return out


@numba.njit(cache=True, nogil=True)
def visible_rows(
    obs: np.ndarray,
    gaze: np.ndarray,
    tgt: np.ndarray,
    cos_half_fov: float,
    range2: float,
    ca: CityArrays,
    lo: int,
    hi: int,
    out: np.ndarray,
) -> None:
    """:func:`visible_kernel`'s rows ``lo:hi`` into ``out[lo:hi]``, with segment-test scratch
    of its own and the GIL released: several threads may fill disjoint rows at once."""
    own = with_scratch(ca)
    for i in range(lo, hi):
        out[i] = visible_pair(
            obs[i, 0], obs[i, 1], gaze[i], tgt[i, 0], tgt[i, 1], cos_half_fov, range2, own
        )


_VISIBLE_BLOCK = 4096  # pairs a thread takes at a time in visible() (far above a thread's wake-up)


@numba.njit(cache=True)
def _ray_kernel(
    origins: np.ndarray, angles: np.ndarray, max_dist: np.ndarray, edges: np.ndarray
) -> np.ndarray:
    n = origins.shape[0]
    out = max_dist.copy()
    for i in range(n):
        ox, oy = origins[i, 0], origins[i, 1]
        rx, ry = math.cos(angles[i]), math.sin(angles[i])
        best = out[i]
        for e in range(edges.shape[0]):
            cx, cy = edges[e, 0], edges[e, 1]
            sx, sy = edges[e, 2] - cx, edges[e, 3] - cy
            den = rx * sy - ry * sx
            if abs(den) < 1e-15:
                continue
            qx, qy = cx - ox, cy - oy
            t = (qx * sy - qy * sx) / den  # distance along the ray
            u = (qx * ry - qy * rx) / den  # position along the edge
            if t > 1e-12 and -1e-12 <= u <= 1.0 + 1e-12 and t < best:
                best = t
        out[i] = best
    return out


@numba.njit(**LEAF)
def free_fraction_bisect(
    ax: float,
    ay: float,
    dx: float,
    dy: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
    iters: int,
) -> float:
    """Bisection on the exact segment test for a blocked move ``a -> a + d``: the largest
    fraction ``lo`` (to ``2**-iters``) found with ``a -> a + lo d`` free (0.0 if none)."""
    lo, hi = 0.0, 1.0  # invariant: a -> a + lo*d is free, a -> a + hi*d is blocked
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if any_blocked(ax, ay, ax + mid * dx, ay + mid * dy, edges, starts, bboxes, touches):
            hi = mid
        else:
            lo = mid
    return lo


@numba.njit(cache=True)
def _max_free_fraction_kernel(
    a: np.ndarray,
    b: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    iters: int,
) -> np.ndarray:
    n = a.shape[0]
    out = np.ones(n)
    touches = np.empty(edges.shape[0] + 2)
    for i in range(n):
        ax, ay = a[i, 0], a[i, 1]
        dx, dy = b[i, 0] - ax, b[i, 1] - ay
        if any_blocked(ax, ay, ax + dx, ay + dy, edges, starts, bboxes, touches):
            out[i] = free_fraction_bisect(ax, ay, dx, dy, edges, starts, bboxes, touches, iters)
    return out


# -- public, vectorized API ------------------------------------------------------------------
def _as_points(x: np.ndarray | tuple[float, float], name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def segments_blocked(city: City, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Vectorized: does each segment ``starts[i] -> ends[i]`` pass strictly inside a building?

    ``starts`` and ``ends`` broadcast against each other (shape ``(..., 2)``); returns bool
    ``(...)``.
    """
    a, b = np.broadcast_arrays(_as_points(starts, "starts"), _as_points(ends, "ends"))
    shape = a.shape[:-1]
    out = _blocked_kernel(
        np.ascontiguousarray(a.reshape(-1, 2)),
        np.ascontiguousarray(b.reshape(-1, 2)),
        city_arrays(city),
    )
    return out.reshape(shape)


def max_free_fraction(
    city: City, starts: np.ndarray, ends: np.ndarray, iters: int = 30
) -> np.ndarray:
    """Largest ``s`` in [0, 1] (to ``2**-iters``) such that ``start -> start + s (end - start)``
    is not blocked; exactly 1.0 when the whole segment is free.

    Every returned fraction is checked with the exact segment test, so moving by it never
    enters a building.
    """
    a, b = np.broadcast_arrays(_as_points(starts, "starts"), _as_points(ends, "ends"))
    shape = a.shape[:-1]
    out = _max_free_fraction_kernel(
        np.ascontiguousarray(a.reshape(-1, 2)),
        np.ascontiguousarray(b.reshape(-1, 2)),
        city.edges,
        city.building_edge_start,
        city.building_bboxes,
        iters,
    )
    return out.reshape(shape)


def in_view_cone(
    observers: np.ndarray,
    gaze: np.ndarray | float,
    targets: np.ndarray,
    fov_deg: float = 45.0,
    view_range: float = math.inf,
) -> np.ndarray:
    """Vectorized cone-and-range test only (no occlusion); see :func:`visible`."""
    p = _as_points(observers, "observers")
    q = _as_points(targets, "targets")
    g = np.asarray(gaze, dtype=np.float64)
    d = q - p
    dist = np.hypot(d[..., 0], d[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        cosang = (d[..., 0] * np.cos(g) + d[..., 1] * np.sin(g)) / dist
    in_cone = (dist == 0.0) | (cosang >= math.cos(math.radians(fov_deg) / 2.0) - 1e-12)
    return in_cone & (dist <= view_range)


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (``a`` itself keeps its flags)."""
    view = a.view()
    view.flags.writeable = False
    return view


def visible(
    city: City,
    observers: np.ndarray,
    gaze: np.ndarray | float,
    targets: np.ndarray,
    fov_deg: float = 45.0,
    view_range: float = math.inf,
) -> np.ndarray:
    """The paper's isovist test, vectorized: is each target seen by its observer?

    Parameters
    ----------
    observers, targets:
        Positions ``(..., 2)``; broadcast with each other and with ``gaze``.
    gaze:
        Gaze angle(s) in radians (0 = +x, counter-clockwise), shape broadcastable to ``(...)``.
    fov_deg:
        Full opening angle of the cone (the paper: 45 degrees).
    view_range:
        Maximum distance (the paper: unlimited; the paper's code used 0.4 in its models).

    Returns
    -------
    Boolean array of the broadcast shape ``(...)``.  Cone and range are tested first so that
    only the surviving pairs pay for the exact line-of-sight test.  Many pairs are split over
    numba's threads (:func:`visible_rows`, blocks of ``_VISIBLE_BLOCK`` pairs); each pair's
    answer is its own, so the result is the same for any thread count.
    """
    if not (0.0 < fov_deg <= 360.0):
        raise ValueError(f"fov_deg must be in (0, 360], got {fov_deg}")
    if not view_range > 0.0:
        raise ValueError(f"view_range must be > 0, got {view_range}")
    p = _as_points(observers, "observers")
    q = _as_points(targets, "targets")
    g = np.asarray(gaze, dtype=np.float64)
    if not np.all(np.isfinite(g)):
        raise ValueError("gaze contains NaN or inf")
    shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1], g.shape)
    p = np.broadcast_to(p, (*shape, 2)).reshape(-1, 2)
    q = np.broadcast_to(q, (*shape, 2)).reshape(-1, 2)
    g = np.broadcast_to(g, shape).reshape(-1)
    cos_half = -1.0 if fov_deg >= 360.0 else math.cos(math.radians(fov_deg) / 2.0)
    range2 = math.inf if math.isinf(view_range) else view_range * view_range
    # C-contiguous (copies only where needed) and seen read-only: one compiled specialization
    p, g, q = (_read_only(np.ascontiguousarray(a)) for a in (p, g, q))
    ca = city_arrays(city)
    out = np.empty(p.shape[0], dtype=np.bool_)

    def work(lo: int, hi: int) -> None:
        visible_rows(p, g, q, cos_half, range2, ca, lo, hi, out)

    run_blocks(work, p.shape[0], _VISIBLE_BLOCK)  # each pair is its own: any thread count
    return out.reshape(shape)


def ray_distances(
    city: City, origin: np.ndarray, angles: np.ndarray, max_dist: float | np.ndarray
) -> np.ndarray:
    """Distance from ``origin`` along each ray angle to the first building edge, capped at
    ``max_dist`` (scalar or per ray)."""
    o = _as_points(origin, "origin")
    ang = np.asarray(angles, dtype=np.float64).reshape(-1)
    o = np.broadcast_to(o, (len(ang), 2))
    md = np.broadcast_to(np.asarray(max_dist, dtype=np.float64), ang.shape)
    return _ray_kernel(
        np.ascontiguousarray(o), ang, np.ascontiguousarray(md, dtype=np.float64), city.edges
    )


def _bounds_distance(
    bounds: tuple[float, float, float, float], o: np.ndarray, ang: np.ndarray
) -> np.ndarray:
    """Distance from o along each angle to the border of the bounds box (o inside it)."""
    x0, y0, x1, y1 = bounds
    c, s = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 0, (x1 - o[0]) / c, np.where(c < 0, (x0 - o[0]) / c, np.inf))
        ty = np.where(s > 0, (y1 - o[1]) / s, np.where(s < 0, (y0 - o[1]) / s, np.inf))
    return np.maximum(np.minimum(tx, ty), 0.0)


def isovist(
    city: City,
    position: np.ndarray | tuple[float, float],
    gaze: float,
    fov_deg: float = 45.0,
    view_range: float = math.inf,
    arc_resolution_deg: float = 0.5,
) -> shapely.Polygon:
    """The visible region of the view cone as a polygon (for rendering).

    Rays are cast at a fine angular grid across the cone plus just either side of every
    building vertex inside it, so building corners are reproduced exactly; the region is cut at
    ``view_range`` and at the map bounds.
    """
    o = _as_points(position, "position")
    half = math.radians(fov_deg) / 2.0
    n_arc = max(2, int(math.ceil(fov_deg / arc_resolution_deg)) + 1)
    angles = [np.linspace(gaze - half, gaze + half, n_arc)]
    verts = city.edges[:, :2]
    va = np.arctan2(verts[:, 1] - o[1], verts[:, 0] - o[0])
    rel = (va - gaze + math.pi) % (2 * math.pi) - math.pi
    inside = np.abs(rel) < half
    vang = gaze + rel[inside]
    angles.append(vang - 1e-7)
    angles.append(vang + 1e-7)
    ang = np.sort(np.concatenate(angles))
    ang = ang[(ang >= gaze - half) & (ang <= gaze + half)]
    cap = np.minimum(_bounds_distance(city.bounds, o, ang), view_range)
    dist = ray_distances(city, o, ang, cap)
    ring = np.column_stack([o[0] + dist * np.cos(ang), o[1] + dist * np.sin(ang)])
    poly = shapely.Polygon(np.vstack([o[None, :], ring]))
    if not poly.is_valid:
        poly = shapely.make_valid(poly)
    return poly
