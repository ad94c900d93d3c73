"""Step 4 of :mod:`planners.rrt`, compiled: the constant-speed walk along a smoothed path
(:func:`walk_path`, a depth-first search over free chords of length ``speed``), the step out of
a slot that no such walk leaves (:func:`escape_move`) and the fallback walk that follows the
path's vertices (:func:`walk_on_path`).

The search's chords from one position are tested through that position's chord fan
(:mod:`planners.paths.fan`): the exact test's booleans, most of them decided from the nearby
walls' arcs without it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from planners.paths.argsort import STACK_ROWS, quick_argsort
from planners.paths.fan import (
    NEAR_MARGIN,
    ChordFan,
    chord_ok,
    exact_chord_ok,
    fan_scratch,
    make_fan,
)
from planners.paths.polyline import cumulative, locate, point_at
from pursuit_env.city_arrays import CityArrays
from pursuit_env.geometry import (
    nearby_buildings,
    segment_free,
)
from pursuit_env.kernel_cache import LEAF

__all__ = ["MAX_REPLANS", "escape_move", "walk_on_path", "walk_path"]

_N_DIRECTIONS = 72  # scan resolution of the corner search (5 degrees)
_MAX_CANDIDATES = 8  # alternative moves kept per position
MAX_REPLANS = 10  # RRT paths rejected as not walkable before the fallback walk
# A move is kept when its end lies within _NEAR_PATH * speed of the path (and makes progress).
_NEAR_PATH = 0.9
# A bisection between two directions one scan step apart ends at a direction between them,
# whose chord end lies within speed * step of the free one's.  The distance to the path is
# 1-Lipschitz, so a free end farther than _NEAR_PATH * speed + _ARC_SLACK * speed * step from
# the path leaves no bisection's end near enough: the bisection is skipped, with the same moves.
_ARC_SLACK = 1.25


@numba.njit(**LEAF)
def _nearest_in_window(
    pts: np.ndarray, cum: np.ndarray, s0: float, s1: float, x: float, y: float
) -> tuple[float, float]:
    """Arc length of the point of the polyline with arc length in [s0, s1] nearest to (x, y),
    and its distance (the first of equal distances).  A segment whose squared distance exceeds
    the best one's square by a relative 1e-9 is passed over before its ``hypot``, which would
    exceed the best (its error is below an ulp): the same answer, fewer ``hypot`` calls."""
    m = pts.shape[0]
    best, best_s = math.inf, s0
    for j in range(locate(cum, m, s0), locate(cum, m, s1) + 1):
        ax, ay = pts[j, 0], pts[j, 1]
        dx, dy = pts[j + 1, 0] - ax, pts[j + 1, 1] - ay
        seg = cum[j + 1] - cum[j]
        lo = max(s0 - cum[j], 0.0)
        hi = min(s1 - cum[j], seg)
        a = seg * seg
        s = lo if a == 0.0 else ((x - ax) * dx + (y - ay) * dy) / seg
        s = min(max(s, lo), hi)
        f = s / seg if seg > 0.0 else 0.0
        ex, ey = ax + f * dx - x, ay + f * dy - y
        if ex * ex + ey * ey > best * best * (1.0 + 1e-9):
            continue  # farther than best by far more than rounding: hypot would be too
        d = math.hypot(ex, ey)
        if d < best:
            best, best_s = d, cum[j] + s
    return best_s, best


@numba.njit(**LEAF)
def _circle_exit(
    pts: np.ndarray, cum: np.ndarray, s0: float, x: float, y: float, r: float
) -> float:
    """Arc length of the first point after arc length s0 where the polyline leaves the circle of
    radius r around (x, y); -1.0 when it never does (it ends inside the circle)."""
    m = pts.shape[0]
    r2 = r * r
    for j in range(locate(cum, m, s0), m - 1):
        seg = cum[j + 1] - cum[j]
        if seg == 0.0:
            continue
        ax, ay = pts[j, 0], pts[j, 1]
        dx, dy = (pts[j + 1, 0] - ax) / seg, (pts[j + 1, 1] - ay) / seg
        ex, ey = ax - x, ay - y
        b = dx * ex + dy * ey
        c = ex * ex + ey * ey - r2
        disc = b * b - c
        if disc < 0.0:
            continue
        s = -b + math.sqrt(disc)  # the larger root: leaving the circle
        if s0 - cum[j] < s <= seg:
            return cum[j] + s
    return -1.0


@numba.njit(**LEAF)
def _bisect_free(fan: ChordFan, blocked: float, free: float) -> float:
    """Direction between ``blocked`` and ``free`` (angles) closest to the blocked one whose
    chord of length speed from the fan's point is free (20 bisection steps, each checked
    exactly)."""
    lo, hi = blocked, free
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        if chord_ok(fan, mid):
            hi = mid
        else:
            lo = mid
    return hi


@numba.njit(**LEAF)
def _first_free_direction(fan: ChordFan, theta0: float) -> tuple[bool, float, float]:
    """The free chord direction from the fan's point closest to theta0 (blocked), scanning
    5-degree steps to either side alternately: (found, that direction, its blocked neighbour
    one step nearer theta0), for :func:`_bisect_free` to refine."""
    step = 2.0 * math.pi / _N_DIRECTIONS
    for k in range(1, _N_DIRECTIONS // 2 + 1):
        for sgn in (1.0, -1.0):
            ang = theta0 + sgn * k * step
            if chord_ok(fan, ang):
                return True, ang, ang - sgn * step
    return False, theta0, theta0


@numba.njit(**LEAF)
def _may_end_near_path(
    x: float,
    y: float,
    ang: float,
    speed: float,
    pts: np.ndarray,
    cum: np.ndarray,
    s0: float,
    s1: float,
) -> bool:
    """Can a bisection that ends within one scan step of direction ``ang`` give a chord end
    within ``_NEAR_PATH * speed`` of the path's window [s0, s1]?  False only where the end of
    ang's own chord is farther than that by more than ``_ARC_SLACK`` times the chord ends'
    largest separation (speed * step): then no bisection's end passes the test."""
    step = 2.0 * math.pi / _N_DIRECTIONS
    px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
    _, dist = _nearest_in_window(pts, cum, s0, s1, px, py)
    return dist <= (_NEAR_PATH + _ARC_SLACK * step) * speed


class _Standpoint(NamedTuple):
    """Where the walk's search stands: the position (x, y), the arc-length window [s_cur, s_hi]
    in which a move must make progress, and the direction theta0 its scans start at."""

    x: float
    y: float
    s_cur: float
    s_hi: float
    theta0: float


@numba.njit(cache=True)
def _alternatives(
    at: _Standpoint,
    pts: np.ndarray,
    cum: np.ndarray,
    fan: ChordFan,
    cand: np.ndarray,
) -> int:
    """Free chords of length speed from ``at``'s (x, y) that make progress along the path.

    Scans ``_N_DIRECTIONS`` directions starting at theta0; every maximal run of free directions
    yields up to three candidates (its two ends, refined by bisection towards the blocked
    neighbours so that the chord grazes the obstacle, and its middle).  A candidate must lie
    within ``_NEAR_PATH * speed`` of the path and advance along it (arc length of its nearest
    path point, searched in [s_cur, s_hi]) by at least 5% of speed; a run end whose candidate
    cannot pass the distance test is not bisected (:func:`_may_end_near_path`).  Writes rows
    (progress, x, y) into ``cand`` sorted by progress, best first; returns their number.
    """
    x, y, s_cur, s_hi, theta0 = at
    speed = fan.speed
    nd = _N_DIRECTIONS
    step = 2.0 * math.pi / nd
    free = np.empty(nd, dtype=np.bool_)
    for d in range(nd):
        free[d] = chord_ok(fan, theta0 + d * step)
    n_all = 0
    tmp = np.empty((3 * nd, 3))
    angs = np.empty(3)  # one run's candidate directions (its ends, its middle)
    if free.all():
        first = 0
    else:
        first = 0
        while free[first]:
            first += 1  # start scanning at a blocked direction so runs do not wrap
    d = 0
    while d < nd:
        k = (first + d) % nd
        if not free[k]:
            d += 1
            continue
        run0 = d
        while d < nd and free[(first + d) % nd]:
            d += 1
        run1 = d - 1
        n_ang = 0
        for end, outward in ((run0, -1), (run1, 1)):
            a_free = theta0 + ((first + end) % nd) * step
            if free.all():
                angs[n_ang] = a_free
                n_ang += 1
                continue
            if not _may_end_near_path(x, y, a_free, speed, pts, cum, s_cur, s_hi):
                continue  # its candidate would fail the distance test below
            angs[n_ang] = _bisect_free(fan, a_free + outward * step, a_free)
            n_ang += 1
        if run1 - run0 >= 2:
            angs[n_ang] = theta0 + ((first + (run0 + run1) // 2) % nd) * step
            n_ang += 1
        for q in range(n_ang):
            px, py = x + speed * math.cos(angs[q]), y + speed * math.sin(angs[q])
            s, dist = _nearest_in_window(pts, cum, s_cur, s_hi, px, py)
            if dist <= _NEAR_PATH * speed and s >= s_cur + 0.05 * speed:
                tmp[n_all, 0], tmp[n_all, 1], tmp[n_all, 2] = s, px, py
                n_all += 1
    keys = np.empty(n_all)  # best progress first: ascending -s, in np.argsort's order
    for q in range(n_all):
        keys[q] = -tmp[q, 0]
    order = np.empty(n_all, dtype=np.int64)
    quick_argsort(keys, n_all, order, np.empty((STACK_ROWS, 2), dtype=np.int64))
    n = min(n_all, cand.shape[0])
    for q in range(n):
        for j in range(3):
            cand[q, j] = tmp[order[q], j]
    return n


@numba.njit(cache=True)
def walk_path(
    pts: np.ndarray,
    speed: float,
    bounds: np.ndarray,
    ca: CityArrays,
) -> np.ndarray:
    """Positions at constant speed along the free polyline ``pts`` (step 4 of
    :mod:`planners.rrt`); an empty array when the search fails.

    Depth-first search: the first choice at every position is the point where the path leaves
    the circle of radius speed (the plain resampling); only where that chord is blocked, or leads
    to a dead end, are the alternatives of :func:`_alternatives` tried, best progress first.
    """
    m = pts.shape[0]
    gx, gy = pts[m - 1, 0], pts[m - 1, 1]
    if m == 1:
        return pts[:1].copy()
    cum = cumulative(pts)
    total = cum[m - 1]
    depth_cap = 4 * int(total / speed) + 64
    budget = 20 * depth_cap
    pos = np.empty((depth_cap + 2, 2))
    arc = np.empty(depth_cap + 2)
    phase = np.zeros(depth_cap + 2, dtype=np.int64)
    nxt = np.zeros(depth_cap + 2, dtype=np.int64)
    ncand = np.zeros(depth_cap + 2, dtype=np.int64)
    cand = np.empty((depth_cap + 2, _MAX_CANDIDATES, 3))
    scratch = fan_scratch(ca)
    pos[0, 0], pos[0, 1] = pts[0, 0], pts[0, 1]
    arc[0] = 0.0
    depth = 0
    expansions = 0
    while True:
        x, y = pos[depth, 0], pos[depth, 1]
        if x == gx and y == gy:
            return pos[: depth + 1].copy()
        if math.hypot(gx - x, gy - y) <= speed and segment_free(x, y, gx, gy, ca):
            pos[depth + 1, 0], pos[depth + 1, 1] = gx, gy
            return pos[: depth + 2].copy()
        expansions += 1
        if expansions > budget:
            return np.empty((0, 2))
        if depth + 1 >= depth_cap:
            phase[depth] = 3
            ncand[depth] = 0
        s_cur = arc[depth]
        if phase[depth] < 3:
            s_exit = _circle_exit(pts, cum, s_cur, x, y, speed)
            if s_exit >= 0.0:
                qx, qy = point_at(pts, cum, s_exit)
            else:
                qx, qy = gx, gy
            if phase[depth] == 0:  # the plain resampling: where the path leaves the circle
                phase[depth] = 1
                if s_exit >= 0.0 and segment_free(x, y, qx, qy, ca):
                    depth += 1
                    pos[depth, 0], pos[depth, 1] = qx, qy
                    arc[depth] = s_exit
                    phase[depth] = 0
                    continue
            # the window and the direction the scans start at (only past the plain resampling)
            s_hi = min(max(s_exit, s_cur + 2.0 * speed) if s_exit >= 0.0 else total, total)
            theta0 = math.atan2(qy - y, qx - x)
            fan = make_fan(x, y, speed, bounds, ca, scratch)  # the chords from here (phases 1, 2)
            if phase[depth] == 1:  # the free chord closest in direction
                phase[depth] = 2
                ok, a_free, a_blocked = _first_free_direction(fan, theta0)
                if ok and _may_end_near_path(x, y, a_free, speed, pts, cum, s_cur, s_hi):
                    ang = _bisect_free(fan, a_blocked, a_free)
                    px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
                    s, dist = _nearest_in_window(pts, cum, s_cur, s_hi, px, py)
                    if dist <= _NEAR_PATH * speed and s >= s_cur + 0.05 * speed:
                        depth += 1
                        pos[depth, 0], pos[depth, 1] = px, py
                        arc[depth] = s
                        phase[depth] = 0
                        continue
            if phase[depth] == 2:  # backtracked here: all alternatives, best progress first
                phase[depth] = 3
                ncand[depth] = _alternatives(
                    _Standpoint(x, y, s_cur, s_hi, theta0),
                    pts,
                    cum,
                    fan,
                    cand[depth],
                )
                nxt[depth] = 0
        if nxt[depth] < ncand[depth]:
            c = nxt[depth]
            nxt[depth] += 1
            depth += 1
            arc[depth] = cand[depth - 1, c, 0]
            pos[depth, 0], pos[depth, 1] = cand[depth - 1, c, 1], cand[depth - 1, c, 2]
            phase[depth] = 0
            continue
        if depth == 0:
            return np.empty((0, 2))
        depth -= 1


@numba.njit(cache=True)
def escape_move(
    x: float,
    y: float,
    gx: float,
    gy: float,
    speed: float,
    bounds: np.ndarray,
    ca: CityArrays,
) -> tuple[bool, float, float]:
    """Of the free moves of length speed from (x, y) (72 directions), the one ending nearest
    to the goal (gx, gy); (False, x, y) when there is none."""
    best = math.inf
    bx, by = x, y
    near = nearby_buildings(
        x, y, NEAR_MARGIN * speed, ca, np.empty(ca.bboxes.shape[0], dtype=np.int64)
    )
    for d in range(_N_DIRECTIONS):
        ang = d * 2.0 * math.pi / _N_DIRECTIONS
        px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
        if exact_chord_ok(x, y, px, py, bounds, near):
            dist = math.hypot(gx - px, gy - py)
            if dist < best:
                best, bx, by = dist, px, py
    return best < math.inf, bx, by


@numba.njit(cache=True)
def walk_on_path(pts: np.ndarray, speed: float, ca: CityArrays) -> tuple[np.ndarray, int]:
    """Fallback walk that never leaves the path: chords of length speed where they are free,
    else a shorter move to the next vertex.  Returns (positions, number of shorter moves)."""
    m = pts.shape[0]
    if m == 1:
        return pts[:1].copy(), 0
    cum = cumulative(pts)
    gx, gy = pts[m - 1, 0], pts[m - 1, 1]
    out = np.empty((int(cum[m - 1] / speed) + m + 2, 2))
    out[0, 0], out[0, 1] = pts[0, 0], pts[0, 1]
    n = 1
    x, y, s = pts[0, 0], pts[0, 1], 0.0
    irregular = 0
    while True:
        if math.hypot(gx - x, gy - y) <= speed and segment_free(x, y, gx, gy, ca):
            out[n, 0], out[n, 1] = gx, gy
            return out[: n + 1].copy(), irregular
        s_exit = _circle_exit(pts, cum, s, x, y, speed)
        qx, qy = gx, gy
        ok = False
        if s_exit >= 0.0:
            qx, qy = point_at(pts, cum, s_exit)
            ok = segment_free(x, y, qx, qy, ca)
        if ok:
            x, y, s = qx, qy, s_exit
        else:
            k = locate(cum, m, s) + 1
            while k < m - 1 and cum[k] <= s:
                k += 1
            x, y, s = pts[k, 0], pts[k, 1], cum[k]
            irregular += 1
        out[n, 0], out[n, 1] = x, y
        n += 1
        if x == gx and y == gy:
            return out[:n].copy(), irregular
