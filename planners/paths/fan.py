"""The chord fan of one standpoint of the walk (:mod:`planners.paths.walk`): which chords of
length ``speed`` from a point are decided without the exact segment test.

The walk's direction scans and bisections test many chords of one length from one point.  The
fan (:func:`make_fan`) holds, for every nearby building edge that some chord could come near:

* its **arc**: the directions in which a chord can come within ``delta`` of the edge.  A
  direction outside every arc gives a chord that stays farther than ``delta`` from every edge.
  It starts at a point outside every building, so it is free.  The exact test says so too: it
  finds no crossing, no vertex on the chord and a midpoint outside, ``delta`` being far above
  its tolerances.
* its **core**: the directions in which the chord crosses the edge with every orientation at
  least ``2 delta`` from zero (the standpoint that far from the edge's line, the chord's end
  past the line by as much, and the edge's ends on either side of the chord by as much).  Such
  a chord is blocked, and the exact test finds that crossing.

A direction in an arc but in no core gets the exact test.  So :func:`chord_ok` is the exact
test's boolean for every direction, bit for bit.  The fan only spares the test, and mostly the chord's sine and cosine, where the
answer is certain.

Why the arcs are safe: a chord point within ``delta`` of an edge point ``Q`` lies within
``reach + delta`` of the standpoint.  So ``Q`` is on the part of the edge inside the disc the
arcs are clipped to, and the chord's direction is that of a point within ``delta`` of that
part: between the tangents to the discs of radius ``delta`` around its two ends.  The arcs and
cores also keep a pad above the rounding of the angles (it scales as ``1 / distance``, as the
tangents' angles do).  No fan is made for a standpoint within ``2 delta`` of an edge, strictly
inside a building, or whose chords could leave the bounds; every chord from it then gets the
exact test.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from pursuit_env.city_arrays import CityArrays
from pursuit_env.clearance import BLOCKED, FREE, UNKNOWN
from pursuit_env.geometry import Nearby, in_box, nearby_buildings, segment_free_near
from pursuit_env.kernel_cache import LEAF

__all__ = [
    "BLOCKED",
    "FREE",
    "NEAR_MARGIN",
    "UNKNOWN",
    "ChordFan",
    "arc_verdict",
    "chord_checks",
    "chord_ok",
    "exact_chord_ok",
    "FanScratch",
    "fan_scratch",
    "fill_arcs",
    "make_fan",
]

# The buildings a fan is made of: those whose box meets the square of half-side
# NEAR_MARGIN * speed around its point (pursuit_env.geometry.nearby_buildings), a little larger
# than speed so that rounding never leaves a chord's end outside it.
NEAR_MARGIN = 1.001
_DELTA = 1e-10  # relative to 1 + |x| + |y|: the clearance that makes a chord free (>> 1e-12)
# A core's orientations are at least 2 max(delta, _TOL * (speed + the edge's and the corner's
# L1 lengths)) from zero: the segment test's tolerances, as distances, are at most
# 2 EPS (speed + those lengths) (pursuit_env.geometry: EPS = 1e-12), 50 times less.
_TOL = 1e-10
_REACH = 1.0 + 1e-9  # a computed chord end lies within _REACH * speed of the standpoint
_CLIP = 1.0 + 1e-7  # the arcs' disc is this much larger than needed (its roots' rounding)
_PAD = 1e-12  # radians added to every arc: the rounding of atan2, the wraps and the chord ends
_SHORT = 1.0 - 1e-9  # a computed chord end lies beyond _SHORT * speed from the standpoint
_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI


class ChordFan(NamedTuple):
    """The chords of length ``speed`` from (x, y) against the buildings of ``near``:
    ``arcs[:n]`` rows (lo, hi) of directions in [0, 2 pi] where a chord may come near an edge,
    and ``cores[:n_core]`` where a chord surely crosses one properly;
    ``n == -1``: no fan (every chord gets the exact test)."""

    x: float
    y: float
    speed: float
    bounds: np.ndarray
    near: Nearby
    arcs: np.ndarray
    n: int
    cores: np.ndarray
    n_core: int


@numba.njit(**LEAF)
def _wrap(a: float) -> float:
    """``a`` in [0, 2 pi)."""
    return a - _TWO_PI * math.floor(a * _INV_TWO_PI)


@numba.njit(**LEAF)
def _signed(a: float) -> float:
    """``a`` in [-pi, pi)."""
    return a - _TWO_PI * math.floor(a * _INV_TWO_PI + 0.5)


@numba.njit(**LEAF)
def _put(rows: np.ndarray, n: int, lo: float, width: float) -> int:
    """Write the arc [lo, lo + width] as rows of [0, 2 pi] (two where it passes 2 pi) at
    ``rows[n]``; return the new count."""
    a = _wrap(lo)
    b = a + width
    rows[n, 0], rows[n, 1] = a, min(b, _TWO_PI)
    if b <= _TWO_PI:
        return n + 1
    rows[n + 1, 0], rows[n + 1, 1] = 0.0, b - _TWO_PI
    return n + 2


@numba.njit(**LEAF)
def _near_arc(
    a1: float, w: float, d1: float, d2: float, delta: float, pad: float
) -> tuple[float, float]:
    """(lo, width): the directions to the points within ``delta`` of a segment, seen from a
    point farther than delta from it; the segment's ends lie at directions ``a1`` and ``a1 + w``
    (``w`` in [-pi, pi): it spans less than pi) and distances ``d1`` and ``d2``.  The tangents
    to the discs of radius delta around the ends bound the arc; it is widened by ``pad``."""
    g1 = math.asin(min(delta / d1, 1.0)) + pad
    g2 = math.asin(min(delta / d2, 1.0)) + pad
    lo, hi = min(-g1, w - g2), max(g1, w + g2)  # relative to a1
    return a1 + lo, hi - lo


@numba.njit(**LEAF)
def fill_arcs(
    x: float,
    y: float,
    speed: float,
    bounds: np.ndarray,
    near: Nearby,
    arcs: np.ndarray,
    cores: np.ndarray,
) -> tuple[int, int]:
    """Write the fan of the chords of length ``speed`` from (x, y) into ``arcs`` and ``cores``
    ((>= 2 E, 2) each, E the city's edges); return the numbers of arcs and of cores, or
    (-1, 0) where no fan applies: the point is within ``2 delta`` of an edge or strictly inside
    a building, or a chord's end could leave ``bounds``.  ``near``:
    :func:`pursuit_env.geometry.nearby_buildings` around (x, y) with a half-side of at least
    ``_REACH * speed``.

    An edge's core: the chords that hit its line at most ``far`` away leave their end at least
    ``2 margin`` past it (where ``rho``, the point's distance to the line, is at least that); of
    those, the ones at an angle of at least ``asin(2 margin / d)`` from both corners (``d``
    their distances) have both corners at least ``2 margin`` from the chord's line.  At an
    angle near pi from a corner, the hit's cone keeps it ``rho`` away.  ``margin`` is ``delta``
    or, where the chord or the edge is long, more (``_TOL``)."""
    delta = _DELTA * (1.0 + abs(x) + abs(y))
    reach = _REACH * speed
    room = reach + delta
    if not (bounds[0] + room < x < bounds[2] - room and bounds[1] + room < y < bounds[3] - room):
        return -1, 0
    r_clip = (reach + 2.0 * delta) * _CLIP
    far2 = r_clip * r_clip  # rounding errs on the side of keeping an edge
    close2 = (2.0 * _CLIP * delta) ** 2
    pad = _PAD * (1.0 + (abs(x) + abs(y)) / speed)
    ca, sel = near.ca, near.sel
    edges, starts = ca.edges, ca.starts
    n = n_core = np.int64(0)  # not the literal 0: one specialization of _put
    for q in range(near.n):
        k = sel[q]
        inside = False
        for e in range(starts[k], starts[k + 1]):
            cx, cy, ex, ey = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
            # ray casting: exact, the point being far from every edge (else no fan, below)
            if (cy > y) != (ey > y) and x < cx + (y - cy) * (ex - cx) / (ey - cy):
                inside = not inside
            dx, dy = ex - cx, ey - cy
            fx, fy = cx - x, cy - y
            l2 = dx * dx + dy * dy
            b = fx * dx + fy * dy
            t = 0.0 if l2 == 0.0 else min(max(-b / l2, 0.0), 1.0)
            ux, uy = fx + t * dx, fy + t * dy
            rho2 = ux * ux + uy * uy  # the squared distance from (x, y) to the edge
            if rho2 > far2:
                continue  # no chord point comes within delta of it
            if rho2 <= close2:
                return -1, 0
            a_c, d_c = math.atan2(fy, fx), math.sqrt(fx * fx + fy * fy)
            a_e, d_e = math.atan2(ey - y, ex - x), math.sqrt((ex - x) ** 2 + (ey - y) ** 2)
            if l2 == 0.0:
                a1, a2, d1, d2 = a_c, a_c, d_c, d_c
            else:  # the part of the edge inside the disc of radius r_clip
                root = math.sqrt(max(b * b - l2 * (fx * fx + fy * fy - far2), 0.0))
                t1, t2 = (-b - root) / l2, (-b + root) / l2
                if t1 >= 1.0 or t2 <= 0.0 or t1 > t2:
                    return -1, 0  # cannot happen for rho < r_clip; no fan rather than a guess
                a1, d1, a2, d2 = a_c, d_c, a_e, d_e
                if t1 > 0.0:
                    px, py = cx + t1 * dx - x, cy + t1 * dy - y
                    a1, d1 = math.atan2(py, px), math.sqrt(px * px + py * py)
                if t2 < 1.0:
                    px, py = cx + t2 * dx - x, cy + t2 * dy - y
                    a2, d2 = math.atan2(py, px), math.sqrt(px * px + py * py)
            lo, width = _near_arc(a1, _signed(a2 - a1), d1, d2, delta, pad)
            if width >= _TWO_PI:
                return -1, 0
            n = _put(arcs, n, lo, width)
            if l2 == 0.0:
                continue
            # the margin: delta, and above the segment test's tolerances for this edge, which
            # grow with the chord's and the edge's lengths and the corner's distance
            margin = max(delta, _TOL * (speed + abs(dx) + abs(dy) + abs(fx) + abs(fy)))
            h = (fx * dy - fy * dx) / math.sqrt(l2)  # signed distance from (x, y) to the line
            rho = abs(h)
            far = _SHORT * speed * rho / (rho + 2.0 * margin) * _SHORT
            if rho < 2.0 * margin or rho >= far:
                continue  # no core
            nu = math.atan2(-dx, dy) if h > 0.0 else math.atan2(dx, -dy)  # towards the line
            half = math.acos(min(rho / far * (1.0 + 1e-12), 1.0))  # rounded down: steep at 1
            w = _signed(a_e - a_c)
            g_c = math.asin(min(2.0 * margin / d_c, 1.0))
            g_e = math.asin(min(2.0 * margin / d_e, 1.0))
            lo, hi = (g_c, w - g_e) if w >= 0.0 else (w + g_e, -g_c)  # relative to a_c
            v = _signed(nu - a_c)
            lo, hi = max(lo, v - half) + pad, min(hi, v + half) - pad
            if hi > lo:
                n_core = _put(cores, n_core, a_c + lo, hi - lo)
        if inside:
            return -1, 0
    return n, n_core


@numba.njit(**LEAF)
def arc_verdict(fan: ChordFan, ang: float) -> int:
    """``FREE``, ``BLOCKED`` or ``UNKNOWN`` for the chord in direction ``ang``, from the fan's
    arcs alone: the exact test's boolean wherever it is not ``UNKNOWN``."""
    if fan.n < 0:
        return UNKNOWN
    t = _wrap(ang)
    cores = fan.cores
    for i in range(fan.n_core):
        if cores[i, 0] <= t <= cores[i, 1]:
            return BLOCKED
    arcs = fan.arcs
    for i in range(fan.n):
        if arcs[i, 0] <= t <= arcs[i, 1]:
            return UNKNOWN
    return FREE


@numba.njit(**LEAF)
def exact_chord_ok(
    x: float, y: float, px: float, py: float, bounds: np.ndarray, near: Nearby
) -> bool:
    """The exact test of the chord (x, y)-(px, py): its end inside ``bounds`` and the chord
    free of the buildings of ``near`` (:func:`pursuit_env.geometry.segment_free_near`)."""
    return in_box(px, py, bounds) and segment_free_near(x, y, px, py, near)


@numba.njit(**LEAF)
def chord_ok(fan: ChordFan, ang: float) -> bool:
    """Is the chord of length ``fan.speed`` from the fan's point in direction ``ang`` inside the
    bounds and free?  The exact test's boolean (:func:`exact_chord_ok` on its end
    ``(x + speed cos ang, y + speed sin ang)``), from the arcs and cores where they are certain (:func:`arc_verdict`), else from
    the exact test."""
    verdict = arc_verdict(fan, ang)
    if verdict >= 0:
        return verdict == FREE
    x, y, speed = fan.x, fan.y, fan.speed
    px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
    return exact_chord_ok(x, y, px, py, fan.bounds, fan.near)


class FanScratch(NamedTuple):
    """The arrays a fan is written into, for many fans in turn (:func:`fan_scratch`)."""

    sel: np.ndarray
    arcs: np.ndarray
    cores: np.ndarray


@numba.njit(cache=True)
def fan_scratch(ca: CityArrays) -> FanScratch:
    """Fresh :class:`FanScratch` for the city ``ca``."""
    e = ca.edges.shape[0]
    return FanScratch(
        np.empty(ca.bboxes.shape[0], dtype=np.int64),
        np.empty((2 * e, 2)),
        np.empty((2 * e, 2)),
    )


@numba.njit(cache=True, inline="always")
def make_fan(
    x: float, y: float, speed: float, bounds: np.ndarray, ca: CityArrays, scratch: FanScratch
) -> ChordFan:
    """The chord fan of (x, y) on the buildings of ``ca`` near it, written into ``scratch``
    (valid until the next fan made in it)."""
    near = nearby_buildings(x, y, NEAR_MARGIN * speed, ca, scratch.sel)
    arcs, cores = scratch.arcs, scratch.cores
    n, n_core = fill_arcs(x, y, speed, bounds, near, arcs, cores)
    return ChordFan(x, y, speed, bounds, near, arcs, n, cores, n_core)


@numba.njit(cache=True)
def chord_checks(
    pts: np.ndarray, angs: np.ndarray, speed: float, bounds: np.ndarray, ca: CityArrays
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For tests and benchmarks: the fan of each point ``pts[i]`` ((P, 2)) and its chords in
    the directions ``angs[i]`` ((P, A)).  Returns the number of arcs per point (-1: no fan),
    and per chord :func:`arc_verdict`, :func:`chord_ok` and the exact test's boolean (int64
    (P,), (P, A), bool (P, A), bool (P, A))."""
    p, a = angs.shape
    scratch = fan_scratch(ca)
    n_arcs = np.empty(p, dtype=np.int64)
    verdict = np.empty((p, a), dtype=np.int64)
    ok = np.empty((p, a), dtype=np.bool_)
    exact = np.empty((p, a), dtype=np.bool_)
    for i in range(p):
        x, y = pts[i, 0], pts[i, 1]
        fan = make_fan(x, y, speed, bounds, ca, scratch)
        n_arcs[i] = fan.n
        for j in range(a):
            ang = angs[i, j]
            verdict[i, j] = arc_verdict(fan, ang)
            ok[i, j] = chord_ok(fan, ang)
            px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
            exact[i, j] = exact_chord_ok(x, y, px, py, bounds, fan.near)
    return n_arcs, verdict, ok, exact
