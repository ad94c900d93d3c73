"""Distributions over paths: OMPL's RRT, exact motion checks, shortcutting, constant speed.

Every RRT run from A to B is one sample of the routes an agent might take (Fig. 1b of Seaman,
van de Meent & Wingate, arXiv 1812.01569).  :class:`PathSampler` turns such a run into exactly
what an agent walks in the env: one position per time step.

Pipeline of one sample
----------------------
1. **Plan** with OMPL's ``geometric.RRT`` on the map's bounds: step ``range`` 0.05, goal bias
   0.25, goal tolerance 0.01 (the paper's code).  Every tree edge is checked *exactly* by a
   custom ``ob.MotionValidator`` that calls the compiled segment test of
   :mod:`pursuit_env.geometry` (a segment is blocked iff it has a point strictly inside a
   building; running along a wall or grazing a corner is allowed).  OMPL's default validator
   only samples states along a segment and lets paths clip corners.  Termination is by
   iterations (``max_iterations`` motion checks; RRT makes one per iteration), never by wall
   clock, so results do not depend on machine load.  RRT stops within ``goal_tolerance`` of
   the goal; the goal itself is appended (through an exactly checked segment).
2. **Shortcut** (``shortcut=True``), compiled: one pass of vertex-to-vertex shortcuts (OMPL's
   ``reduceVertices``) and one pass of point-to-point shortcuts between random points on the
   path's edges (OMPL's ``partialShortcutPath``), each with as many random attempts as the raw
   path has vertices and endpoints at most ``shortcut_range_ratio`` of the path apart.  Every
   shortcut is checked exactly.  The attempts are few and local, so a sample keeps the route
   (the side of each building) its RRT tree found: routes vary from sample to sample.
3. **Smooth**: ``smooth_iterations`` passes of Chaikin-style corner cutting.  A corner ``v``
   between neighbours ``a`` and ``b`` is replaced by the chord between ``v + c (a - v)/|a - v|``
   and ``v + c (b - v)/|b - v|`` with ``c = smooth_fraction * min(|a - v|, |b - v|)``; when the
   chord is blocked, ``c/2`` and ``c/4`` are tried, then the corner is kept.  The rest of the
   path is made of pieces of collision-free edges, so the smoothed path is collision-free.
4. **Walk at constant speed**: from the start, the next position is where the smoothed path
   leaves the circle of radius ``speed`` around the current position, so every move is a
   straight chord of length exactly ``speed``; every chord is checked exactly.  At a corner
   the chord cuts across the inside of the turn.  Where it is blocked, the free chord of length
   ``speed`` closest in direction is taken instead (5 degree scan to both sides, refined by 20
   bisection steps: it grazes the building's corner), provided its end stays within
   ``0.9 * speed`` of the path and advances along it.  Where that leads into a dead end (a
   sharp turn into an alley not much wider than a step) the walk backtracks: a depth-first
   search over all free chords (72 directions; both ends and the middle of every free
   interval), best progress first.  The goal is entered by the last move (at most ``speed``)
   once it is within ``speed`` and visible.  An RRT path that cannot be walked this way is
   rejected and RRT plans again (:attr:`PathSampler.rejected_paths`; none in 1,000 landmark
   pairs on Bremen, about 1% of pairs of random free points): an agent moving in fixed steps
   cannot take it.  When 11 plans in a row fail, the start lies in a slot that no move of
   length ``speed`` leads along; the walk then first steps out of it (the free move of length
   ``speed`` that ends nearest to the goal) and plans from there.  Only if that fails too does
   the walk follow the path and its vertices exactly, making some moves shorter
   (:attr:`PathSampler.irregular_steps`; none in 13,000 random pairs on Bremen).

Seeding: OMPL's RNG is process-global and only planners created after ``RNG.setSeed`` use the
seed.  Each call of :meth:`PathSampler.sample` / :meth:`PathSampler.sample_many` draws one
OMPL seed from the caller's ``numpy.random.Generator``, seeds OMPL, builds a fresh ``RRT`` and
runs its queries (``clear()`` between them); the shortcut pass draws its uniforms from the same
Generator.  The same Generator state therefore gives the same paths, bit for bit, in any
process.  No OMPL object lives in a module global (nanobind reports leaks at exit otherwise);
a sampler pickles without its OMPL objects and rebuilds them lazily.

This is the only library module that imports ``ompl`` (``scripts/bench_rrt.py`` also uses it
directly, to measure OMPL's own cost per iteration).
"""

from __future__ import annotations

import atexit
import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from pursuit_env.city import City, load_city
from pursuit_env.core import DEFAULT_SPEED
from pursuit_env.geometry import any_blocked, point_strictly_inside

__all__ = ["RRTConfig", "PathSampler", "PlanningError", "set_ompl_log_level"]

PointLike = str | Sequence[float] | np.ndarray
PointsLike = str | Sequence[Any] | np.ndarray
RngLike = np.random.Generator | int | None

_OMPL_SEED_HIGH = 2**31 - 1  # OMPL seeds are uint32; 0 is reserved (OMPL warns on it)


class PlanningError(RuntimeError):
    """RRT found no path within ``RRTConfig.max_iterations`` iterations."""


@dataclass(frozen=True)
class RRTConfig:
    """Settings of :class:`PathSampler`.

    ============================  =========  ====================================================
    field                         default    meaning
    ============================  =========  ====================================================
    ``range``                     0.05       RRT step: longest tree edge (paper's code)
    ``goal_bias``                 0.25       probability of sampling the goal (paper's code)
    ``goal_tolerance``            0.01       RRT stops this close to the goal (paper's code);
                                             the goal itself is appended
    ``max_iterations``            200,000    RRT iterations (= exact motion checks) before
                                             :class:`PlanningError`; see below
    ``speed``                     0.0583     distance per env step: every move of a sampled
                                             path has this length
    ``shortcut``                  True       shortcut the raw RRT path (step 2 of the module
                                             docstring)
    ``shortcut_range_ratio``      0.33       farthest shortcut, as a fraction of the path
                                             (OMPL's default)
    ``smooth_iterations``         2          corner-cutting passes (0 disables)
    ``smooth_fraction``           0.25       corner cut, as a fraction of the shorter adjacent
                                             edge (Chaikin's 1/4), in (0, 0.5]
    ============================  =========  ====================================================

    ``max_iterations``: the paper's code bounded RRT by time; we bound it by iterations so that
    results do not depend on machine load.  Measured on Bremen (10,000 queries each): between
    landmarks the median query takes 136 iterations, the 99.9th percentile 4,800, the maximum
    8,500; between random free points median 270, 99.9th percentile 29,000, maximum 122,000
    (a point deep in a narrow slot between buildings).  200,000 essentially never fails for
    points agents reach; a truly unreachable goal costs about 4 s before the error (the tree
    grows to 10^5 nodes).  Points in slivers of free space can exhaust it: e.g. the strip
    0.005 high between building 13 and the top of the map, reachable only by moves within a
    few degrees of horizontal.  The paper's "trajectory optimizer" is
    replaced by shortcutting plus corner cutting (steps 2-3).
    """

    range: float = 0.05
    goal_bias: float = 0.25
    goal_tolerance: float = 0.01
    max_iterations: int = 200_000
    speed: float = DEFAULT_SPEED
    shortcut: bool = True
    shortcut_range_ratio: float = 0.33
    smooth_iterations: int = 2
    smooth_fraction: float = 0.25

    def __post_init__(self) -> None:
        def number(name: str) -> float:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ValueError(f"RRTConfig.{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"RRTConfig.{name} must be finite, got {value!r}")
            return float(value)

        def integer(name: str, low: int) -> None:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f"RRTConfig.{name} must be an int, got {value!r}")
            if value < low:
                raise ValueError(f"RRTConfig.{name} must be >= {low}, got {value}")

        for name in ("range", "speed", "goal_tolerance"):
            if not number(name) > 0:
                raise ValueError(f"RRTConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= number("goal_bias") <= 1.0:
            raise ValueError(f"RRTConfig.goal_bias must be in [0, 1], got {self.goal_bias!r}")
        if not 0.0 < number("shortcut_range_ratio") <= 1.0:
            raise ValueError(
                "RRTConfig.shortcut_range_ratio must be in (0, 1], "
                f"got {self.shortcut_range_ratio!r}"
            )
        if not 0.0 < number("smooth_fraction") <= 0.5:
            raise ValueError(
                f"RRTConfig.smooth_fraction must be in (0, 0.5], got {self.smooth_fraction!r}"
            )
        integer("max_iterations", 1)
        integer("smooth_iterations", 0)
        if not isinstance(self.shortcut, bool):
            raise ValueError(f"RRTConfig.shortcut must be a bool, got {self.shortcut!r}")


# -- OMPL logging ------------------------------------------------------------------------------
_log_level_chosen = False


def set_ompl_log_level(level: str = "none") -> None:
    """Set OMPL's log level: ``"none"`` (the default once a sampler is built), ``"error"``,
    ``"warn"``, ``"info"`` or ``"debug"``."""
    global _log_level_chosen
    levels = {
        "none": ou.LogLevel.LOG_NONE,
        "error": ou.LogLevel.LOG_ERROR,
        "warn": ou.LogLevel.LOG_WARN,
        "info": ou.LogLevel.LOG_INFO,
        "debug": ou.LogLevel.LOG_DEBUG,
    }
    if level not in levels:
        raise ValueError(f"unknown OMPL log level {level!r}; choose from {', '.join(levels)}")
    ou.setLogLevel(levels[level])
    _log_level_chosen = True


def _quiet_ompl_once() -> None:
    if not _log_level_chosen:
        set_ompl_log_level("none")


# -- compiled geometry ---------------------------------------------------------------------------
@numba.njit(cache=True)
def _segment_free(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> bool:
    """Exact: the segment a-b has no point strictly inside a building."""
    return not any_blocked(ax, ay, bx, by, edges, starts, bboxes, touches)


@numba.njit(cache=True)
def _in_box(x: float, y: float, bounds: np.ndarray) -> bool:
    return bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]


@numba.njit(cache=True)
def _point_free(
    x: float,
    y: float,
    bounds: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
) -> bool:
    """Inside the closed bounds and not strictly inside a building."""
    if not _in_box(x, y, bounds):
        return False
    for k in range(bboxes.shape[0]):
        inside_box = bboxes[k, 0] < x < bboxes[k, 2] and bboxes[k, 1] < y < bboxes[k, 3]
        if inside_box and point_strictly_inside(x, y, edges, starts[k], starts[k + 1]):
            return False
    return True


@numba.njit(cache=True)
def _points_status(
    pts: np.ndarray, bounds: np.ndarray, edges: np.ndarray, starts: np.ndarray, bboxes: np.ndarray
) -> np.ndarray:
    """Per point: 0 free, 1 outside the bounds, 2 strictly inside a building."""
    out = np.zeros(pts.shape[0], dtype=np.int8)
    for i in range(pts.shape[0]):
        x, y = pts[i, 0], pts[i, 1]
        if not _in_box(x, y, bounds):
            out[i] = 1
        elif not _point_free(x, y, bounds, edges, starts, bboxes):
            out[i] = 2
    return out


@numba.njit(cache=True)
def _attach_goal(
    raw: np.ndarray,
    gx: float,
    gy: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> np.ndarray:
    """End the RRT path exactly at the goal through a free segment.

    RRT stops within the goal tolerance; join the goal to the last vertex that sees it (the last
    one unless that segment clips a corner).  Returns an empty array when no vertex sees it.
    """
    n = raw.shape[0]
    if raw[n - 1, 0] == gx and raw[n - 1, 1] == gy:
        return raw.copy()
    for k in range(n - 1, -1, -1):
        if _segment_free(raw[k, 0], raw[k, 1], gx, gy, edges, starts, bboxes, touches):
            out = np.empty((k + 2, 2))
            out[: k + 1] = raw[: k + 1]
            out[k + 1, 0] = gx
            out[k + 1, 1] = gy
            return out
    return np.empty((0, 2))


@numba.njit(cache=True)
def _uniform_int(u: float, lo: int, hi: int) -> int:
    """Map a uniform in [0, 1) to an int in [lo, hi]."""
    k = lo + int(u * (hi - lo + 1))
    return hi if k > hi else k


@numba.njit(cache=True)
def _reduce_vertices(
    pts: np.ndarray,
    m: int,
    u: np.ndarray,
    attempts: int,
    range_ratio: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> int:
    """OMPL's ``reduceVertices`` in place on ``pts[:m]``: try to join random vertex pairs at
    most ``range_ratio`` of the path apart, dropping the vertices between them.  Uses
    ``u[:2 * attempts]``; returns the new vertex count."""
    for a in range(attempts):
        if m < 3:
            break
        max_n = m - 1
        span = 1 + int(math.floor(0.5 + m * range_ratio))
        p1 = _uniform_int(u[2 * a], 0, max_n)
        p2 = _uniform_int(u[2 * a + 1], max(p1 - span, 0), min(max_n, p1 + span))
        if abs(p1 - p2) < 2:
            if p1 < max_n - 1:
                p2 = p1 + 2
            elif p1 > 1:
                p2 = p1 - 2
            else:
                continue
        if p1 > p2:
            p1, p2 = p2, p1
        if _segment_free(
            pts[p1, 0], pts[p1, 1], pts[p2, 0], pts[p2, 1], edges, starts, bboxes, touches
        ):
            shift = p2 - p1 - 1
            for k in range(p2, m):
                pts[k - shift] = pts[k]
            m -= shift
    return m


@numba.njit(cache=True)
def _locate(cum: np.ndarray, m: int, s: float) -> int:
    """Index i of the edge pts[i] -> pts[i + 1] holding arc length s (cum = cumulative lengths)."""
    lo, hi = 0, m - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if cum[mid] <= s:
            lo = mid
        else:
            hi = mid - 1
    return lo


@numba.njit(cache=True)
def _partial_shortcut(
    pts: np.ndarray,
    m: int,
    u: np.ndarray,
    attempts: int,
    range_ratio: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> int:
    """Like OMPL's ``partialShortcutPath``, in place on ``pts[:m]`` (capacity >= m + attempts):
    join two random points on different edges, at most ``range_ratio`` of the path's length
    apart, when the straight segment between them is free.  Uses ``u[:2 * attempts]``."""
    cum = np.empty(pts.shape[0])
    tmp = np.empty_like(pts)
    for a in range(attempts):
        if m < 3:
            break
        cum[0] = 0.0
        for i in range(m - 1):
            cum[i + 1] = cum[i] + math.hypot(pts[i + 1, 0] - pts[i, 0], pts[i + 1, 1] - pts[i, 1])
        total = cum[m - 1]
        if total <= 0.0:
            break
        s1 = u[2 * a] * total
        s2 = s1 + (2.0 * u[2 * a + 1] - 1.0) * range_ratio * total
        s2 = min(max(s2, 0.0), total)
        if s1 > s2:
            s1, s2 = s2, s1
        i1 = _locate(cum, m, s1)
        i2 = _locate(cum, m, s2)
        if i1 == i2:
            continue
        len1 = cum[i1 + 1] - cum[i1]
        len2 = cum[i2 + 1] - cum[i2]
        t1 = (s1 - cum[i1]) / len1 if len1 > 0.0 else 0.0
        t2 = (s2 - cum[i2]) / len2 if len2 > 0.0 else 0.0
        ax = pts[i1, 0] + t1 * (pts[i1 + 1, 0] - pts[i1, 0])
        ay = pts[i1, 1] + t1 * (pts[i1 + 1, 1] - pts[i1, 1])
        bx = pts[i2, 0] + t2 * (pts[i2 + 1, 0] - pts[i2, 0])
        by = pts[i2, 1] + t2 * (pts[i2 + 1, 1] - pts[i2, 1])
        if not _segment_free(ax, ay, bx, by, edges, starts, bboxes, touches):
            continue
        # new path: pts[:i1+1], a, b, pts[i2+1:] (a / b dropped where they coincide with a
        # vertex): at least one vertex out, at most two in, so m grows by at most 1 per attempt
        n = 0
        for k in range(i1 + 1):
            tmp[n] = pts[k]
            n += 1
        if ax != tmp[n - 1, 0] or ay != tmp[n - 1, 1]:
            tmp[n, 0] = ax
            tmp[n, 1] = ay
            n += 1
        if bx != tmp[n - 1, 0] or by != tmp[n - 1, 1]:
            tmp[n, 0] = bx
            tmp[n, 1] = by
            n += 1
        for k in range(i2 + 1, m):
            if pts[k, 0] != tmp[n - 1, 0] or pts[k, 1] != tmp[n - 1, 1]:
                tmp[n] = pts[k]
                n += 1
        for k in range(n):
            pts[k] = tmp[k]
        m = n
    return m


@numba.njit(cache=True)
def _cut_corners(
    pts: np.ndarray,
    fraction: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> np.ndarray:
    """One pass of Chaikin-style corner cutting; blocked cuts are halved twice, then skipped."""
    m = pts.shape[0]
    if m < 3:
        return pts.copy()
    out = np.empty((2 * m, 2))
    out[0] = pts[0]
    n = 1
    for i in range(1, m - 1):
        vx, vy = pts[i, 0], pts[i, 1]
        ax, ay = pts[i - 1, 0] - vx, pts[i - 1, 1] - vy
        bx, by = pts[i + 1, 0] - vx, pts[i + 1, 1] - vy
        la = math.hypot(ax, ay)
        lb = math.hypot(bx, by)
        done = False
        if la > 0.0 and lb > 0.0:
            cut = fraction * min(la, lb)
            for _ in range(3):
                qx, qy = vx + cut * ax / la, vy + cut * ay / la
                rx, ry = vx + cut * bx / lb, vy + cut * by / lb
                if _segment_free(qx, qy, rx, ry, edges, starts, bboxes, touches):
                    out[n, 0], out[n, 1] = qx, qy
                    out[n + 1, 0], out[n + 1, 1] = rx, ry
                    n += 2
                    done = True
                    break
                cut *= 0.5
        if not done:
            out[n, 0], out[n, 1] = vx, vy
            n += 1
    out[n] = pts[m - 1]
    return out[: n + 1].copy()


@numba.njit(cache=True)
def _cumulative(pts: np.ndarray) -> np.ndarray:
    """Arc length at each vertex of the polyline."""
    m = pts.shape[0]
    cum = np.zeros(m)
    for i in range(m - 1):
        cum[i + 1] = cum[i] + math.hypot(pts[i + 1, 0] - pts[i, 0], pts[i + 1, 1] - pts[i, 1])
    return cum


@numba.njit(cache=True)
def _nearest_in_window(
    pts: np.ndarray, cum: np.ndarray, s0: float, s1: float, x: float, y: float
) -> tuple[float, float]:
    """Arc length of the point of the polyline with arc length in [s0, s1] nearest to (x, y),
    and its distance."""
    m = pts.shape[0]
    best, best_s = math.inf, s0
    for j in range(_locate(cum, m, s0), _locate(cum, m, s1) + 1):
        ax, ay = pts[j, 0], pts[j, 1]
        dx, dy = pts[j + 1, 0] - ax, pts[j + 1, 1] - ay
        seg = cum[j + 1] - cum[j]
        lo = max(s0 - cum[j], 0.0)
        hi = min(s1 - cum[j], seg)
        a = seg * seg
        s = lo if a == 0.0 else ((x - ax) * dx + (y - ay) * dy) / seg
        s = min(max(s, lo), hi)
        f = s / seg if seg > 0.0 else 0.0
        d = math.hypot(ax + f * dx - x, ay + f * dy - y)
        if d < best:
            best, best_s = d, cum[j] + s
    return best_s, best


@numba.njit(cache=True)
def _circle_exit(
    pts: np.ndarray, cum: np.ndarray, s0: float, x: float, y: float, r: float
) -> float:
    """Arc length of the first point after arc length s0 where the polyline leaves the circle of
    radius r around (x, y); -1.0 when it never does (it ends inside the circle)."""
    m = pts.shape[0]
    r2 = r * r
    for j in range(_locate(cum, m, s0), m - 1):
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


@numba.njit(cache=True)
def _point_at(pts: np.ndarray, cum: np.ndarray, s: float) -> tuple[float, float]:
    m = pts.shape[0]
    j = _locate(cum, m, s)
    seg = cum[j + 1] - cum[j]
    f = min(max((s - cum[j]) / seg, 0.0), 1.0) if seg > 0.0 else 0.0
    return (
        pts[j, 0] + f * (pts[j + 1, 0] - pts[j, 0]),
        pts[j, 1] + f * (pts[j + 1, 1] - pts[j, 1]),
    )


_N_DIRECTIONS = 72  # scan resolution of the corner search (5 degrees)
_MAX_CANDIDATES = 8  # alternative moves kept per position
_MAX_REPLANS = 10  # RRT paths rejected as not walkable before the fallback walk


@numba.njit(cache=True)
def _chord_ok(
    x: float,
    y: float,
    px: float,
    py: float,
    bounds: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> bool:
    return _in_box(px, py, bounds) and _segment_free(x, y, px, py, edges, starts, bboxes, touches)


@numba.njit(cache=True)
def _bisect_free(
    x: float,
    y: float,
    blocked: float,
    free: float,
    speed: float,
    bounds: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> float:
    """Direction between ``blocked`` and ``free`` (angles) closest to the blocked one whose
    chord of length speed is free (20 bisection steps, each checked exactly)."""
    lo, hi = blocked, free
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        if _chord_ok(
            x,
            y,
            x + speed * math.cos(mid),
            y + speed * math.sin(mid),
            bounds,
            edges,
            starts,
            bboxes,
            touches,
        ):
            hi = mid
        else:
            lo = mid
    return hi


@numba.njit(cache=True)
def _nearest_free_direction(
    x: float,
    y: float,
    theta0: float,
    speed: float,
    bounds: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> tuple[bool, float]:
    """The free chord direction closest to theta0 (blocked), scanning 5-degree steps to either
    side alternately and refining the first free one by bisection."""
    step = 2.0 * math.pi / _N_DIRECTIONS
    for k in range(1, _N_DIRECTIONS // 2 + 1):
        for sgn in (1.0, -1.0):
            ang = theta0 + sgn * k * step
            if _chord_ok(
                x,
                y,
                x + speed * math.cos(ang),
                y + speed * math.sin(ang),
                bounds,
                edges,
                starts,
                bboxes,
                touches,
            ):
                return True, _bisect_free(
                    x, y, ang - sgn * step, ang, speed, bounds, edges, starts, bboxes, touches
                )
    return False, theta0


@numba.njit(cache=True)
def _alternatives(
    x: float,
    y: float,
    s_cur: float,
    s_hi: float,
    theta0: float,
    pts: np.ndarray,
    cum: np.ndarray,
    speed: float,
    bounds: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
    cand: np.ndarray,
) -> int:
    """Free chords of length speed from (x, y) that make progress along the path.

    Scans ``_N_DIRECTIONS`` directions starting at theta0; every maximal run of free directions
    yields up to three candidates (its two ends, refined by bisection towards the blocked
    neighbours so that the chord grazes the obstacle, and its middle).  A candidate must lie
    within 0.9 * speed of the path and advance along it (arc length of its nearest path point,
    searched in [s_cur, s_hi]) by at least 5% of speed.  Writes rows (progress, x, y) into
    ``cand`` sorted by progress, best first; returns their number.
    """
    nd = _N_DIRECTIONS
    step = 2.0 * math.pi / nd
    free = np.empty(nd, dtype=np.bool_)
    for d in range(nd):
        ang = theta0 + d * step
        free[d] = _chord_ok(
            x,
            y,
            x + speed * math.cos(ang),
            y + speed * math.sin(ang),
            bounds,
            edges,
            starts,
            bboxes,
            touches,
        )
    n_all = 0
    tmp = np.empty((3 * nd, 3))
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
        angs = np.empty(3)
        n_ang = 0
        for end, outward in ((run0, -1), (run1, 1)):
            a_free = theta0 + ((first + end) % nd) * step
            if free.all():
                angs[n_ang] = a_free
                n_ang += 1
                continue
            angs[n_ang] = _bisect_free(
                x, y, a_free + outward * step, a_free, speed, bounds, edges, starts, bboxes, touches
            )
            n_ang += 1
        if run1 - run0 >= 2:
            angs[n_ang] = theta0 + ((first + (run0 + run1) // 2) % nd) * step
            n_ang += 1
        for q in range(n_ang):
            px, py = x + speed * math.cos(angs[q]), y + speed * math.sin(angs[q])
            s, dist = _nearest_in_window(pts, cum, s_cur, s_hi, px, py)
            if dist <= 0.9 * speed and s >= s_cur + 0.05 * speed:
                tmp[n_all, 0], tmp[n_all, 1], tmp[n_all, 2] = s, px, py
                n_all += 1
    order = np.argsort(-tmp[:n_all, 0])
    n = min(n_all, cand.shape[0])
    for q in range(n):
        cand[q] = tmp[order[q]]
    return n


@numba.njit(cache=True)
def _walk(
    pts: np.ndarray,
    speed: float,
    bounds: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> np.ndarray:
    """Positions at constant speed along the free polyline ``pts`` (step 4 of the module
    docstring); an empty array when the search fails.

    Depth-first search: the first choice at every position is the point where the path leaves
    the circle of radius speed (the plain resampling); only where that chord is blocked, or leads
    to a dead end, are the alternatives of :func:`_alternatives` tried, best progress first.
    """
    m = pts.shape[0]
    gx, gy = pts[m - 1, 0], pts[m - 1, 1]
    if m == 1:
        return pts[:1].copy()
    cum = _cumulative(pts)
    total = cum[m - 1]
    depth_cap = 4 * int(total / speed) + 64
    budget = 20 * depth_cap
    pos = np.empty((depth_cap + 2, 2))
    arc = np.empty(depth_cap + 2)
    phase = np.zeros(depth_cap + 2, dtype=np.int64)
    nxt = np.zeros(depth_cap + 2, dtype=np.int64)
    ncand = np.zeros(depth_cap + 2, dtype=np.int64)
    cand = np.empty((depth_cap + 2, _MAX_CANDIDATES, 3))
    pos[0, 0], pos[0, 1] = pts[0, 0], pts[0, 1]
    arc[0] = 0.0
    depth = 0
    expansions = 0
    while True:
        x, y = pos[depth, 0], pos[depth, 1]
        if x == gx and y == gy:
            return pos[: depth + 1].copy()
        if math.hypot(gx - x, gy - y) <= speed and _segment_free(
            x, y, gx, gy, edges, starts, bboxes, touches
        ):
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
                qx, qy = _point_at(pts, cum, s_exit)
            else:
                qx, qy = gx, gy
            s_hi = min(max(s_exit, s_cur + 2.0 * speed) if s_exit >= 0.0 else total, total)
            theta0 = math.atan2(qy - y, qx - x)
            if phase[depth] == 0:  # the plain resampling: where the path leaves the circle
                phase[depth] = 1
                if s_exit >= 0.0 and _segment_free(x, y, qx, qy, edges, starts, bboxes, touches):
                    depth += 1
                    pos[depth, 0], pos[depth, 1] = qx, qy
                    arc[depth] = s_exit
                    phase[depth] = 0
                    continue
            if phase[depth] == 1:  # the free chord closest in direction
                phase[depth] = 2
                ok, ang = _nearest_free_direction(
                    x, y, theta0, speed, bounds, edges, starts, bboxes, touches
                )
                if ok:
                    px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
                    s, dist = _nearest_in_window(pts, cum, s_cur, s_hi, px, py)
                    if dist <= 0.9 * speed and s >= s_cur + 0.05 * speed:
                        depth += 1
                        pos[depth, 0], pos[depth, 1] = px, py
                        arc[depth] = s
                        phase[depth] = 0
                        continue
            if phase[depth] == 2:  # backtracked here: all alternatives, best progress first
                phase[depth] = 3
                ncand[depth] = _alternatives(
                    x,
                    y,
                    s_cur,
                    s_hi,
                    theta0,
                    pts,
                    cum,
                    speed,
                    bounds,
                    edges,
                    starts,
                    bboxes,
                    touches,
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
def _escape_move(
    x: float,
    y: float,
    gx: float,
    gy: float,
    speed: float,
    bounds: np.ndarray,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
    touches: np.ndarray,
) -> tuple[bool, float, float]:
    """Of the free moves of length speed from (x, y) (72 directions), the one ending nearest
    to the goal (gx, gy); (False, x, y) when there is none."""
    best = math.inf
    bx, by = x, y
    for d in range(_N_DIRECTIONS):
        ang = d * 2.0 * math.pi / _N_DIRECTIONS
        px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
        if _chord_ok(x, y, px, py, bounds, edges, starts, bboxes, touches):
            dist = math.hypot(gx - px, gy - py)
            if dist < best:
                best, bx, by = dist, px, py
    return best < math.inf, bx, by


@numba.njit(cache=True)
def _walk_on_path(
    pts: np.ndarray, speed: float, edges, starts, bboxes, touches
) -> tuple[np.ndarray, int]:
    """Fallback walk that never leaves the path: chords of length speed where they are free,
    else a shorter move to the next vertex.  Returns (positions, number of shorter moves)."""
    m = pts.shape[0]
    if m == 1:
        return pts[:1].copy(), 0
    cum = _cumulative(pts)
    gx, gy = pts[m - 1, 0], pts[m - 1, 1]
    out = np.empty((int(cum[m - 1] / speed) + m + 2, 2))
    out[0] = pts[0]
    n = 1
    x, y, s = pts[0, 0], pts[0, 1], 0.0
    irregular = 0
    while True:
        if math.hypot(gx - x, gy - y) <= speed and _segment_free(
            x, y, gx, gy, edges, starts, bboxes, touches
        ):
            out[n, 0], out[n, 1] = gx, gy
            return out[: n + 1].copy(), irregular
        s_exit = _circle_exit(pts, cum, s, x, y, speed)
        qx, qy = gx, gy
        ok = False
        if s_exit >= 0.0:
            qx, qy = _point_at(pts, cum, s_exit)
            ok = _segment_free(x, y, qx, qy, edges, starts, bboxes, touches)
        if ok:
            x, y, s = qx, qy, s_exit
        else:
            k = _locate(cum, m, s) + 1
            while k < m - 1 and cum[k] <= s:
                k += 1
            x, y, s = pts[k, 0], pts[k, 1], cum[k]
            irregular += 1
        out[n, 0], out[n, 1] = x, y
        n += 1
        if x == gx and y == gy:
            return out[:n].copy(), irregular


@numba.njit(cache=True)
def _smooth_path(
    raw: np.ndarray,
    u: np.ndarray,
    shortcut: bool,
    range_ratio: float,
    smooth_iterations: int,
    smooth_fraction: float,
    edges: np.ndarray,
    starts: np.ndarray,
    bboxes: np.ndarray,
) -> np.ndarray:
    """Steps 2-3 for one path that already ends at the goal; ``u`` holds 4 * len(raw) uniforms."""
    touches = np.empty(edges.shape[0] + 2)
    m = raw.shape[0]
    attempts = m
    pts = np.empty((m + 2 * attempts + 2, 2))
    pts[:m] = raw
    if shortcut:
        m = _reduce_vertices(
            pts, m, u[: 2 * attempts], attempts, range_ratio, edges, starts, bboxes, touches
        )
        m = _partial_shortcut(
            pts, m, u[2 * attempts :], attempts, range_ratio, edges, starts, bboxes, touches
        )
    path = pts[:m].copy()
    for _ in range(smooth_iterations):
        path = _cut_corners(path, smooth_fraction, edges, starts, bboxes, touches)
    return path


# -- OMPL adapter --------------------------------------------------------------------------------
class _IterationCapReached(Exception):
    """Raised inside the motion validator to stop RRT after max_iterations checks."""


_segment_checkers: dict[bytes, Any] = {}


def _segment_checker(city: City) -> Any:
    """``free(ax, ay, bx, by) -> bool``: the exact check with the city's arrays compiled in.

    Four float arguments instead of four more arrays halve numba's per-call dispatch cost in
    the motion validator, the hot path (one call per RRT iteration).  Compiled once per map
    and process (about 1 s; numba cannot cache closures on disk) and memoized by the map's
    edge data.  Plain compiled functions, no OMPL objects.
    """
    key = city.edges.tobytes() + city.building_edge_start.tobytes()
    checker = _segment_checkers.get(key)
    if checker is None:
        edges = np.array(city.edges)
        starts = np.array(city.building_edge_start)
        bboxes = np.array(city.building_bboxes)
        n_touch = edges.shape[0] + 2

        @numba.njit
        def free(ax: float, ay: float, bx: float, by: float) -> bool:
            return not any_blocked(ax, ay, bx, by, edges, starts, bboxes, np.empty(n_touch))

        free(0.0, 0.0, 0.0, 0.0)  # compile now, not inside the first RRT query
        checker = _segment_checkers[key] = free
    return checker


class _ExactMotionValidator(ob.MotionValidator):
    """Exact segment-vs-buildings check (compiled), counting calls (= RRT iterations).

    Holds only plain data: a reference back to the sampler would make a cycle through C++ that
    Python's garbage collector cannot see.
    """

    def __init__(self, si: Any, city: City):
        super().__init__(si)
        self.free = _segment_checker(city)
        self.left = 0  # iterations left in this query's budget

    def checkMotion(self, s1: Any, s2: Any) -> bool:  # noqa: N802 (OMPL's name)
        self.left -= 1
        if self.left < 0:
            raise _IterationCapReached
        return self.free(s1[0], s1[1], s2[0], s2[1])


class _OmplContext:
    """Space, space information, motion validator and problem definition for one city."""

    def __init__(self, city: City, config: RRTConfig) -> None:
        _quiet_ompl_once()
        x0, y0, x1, y1 = city.bounds
        self.space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, x0)
        bounds.setLow(1, y0)
        bounds.setHigh(0, x1)
        bounds.setHigh(1, y1)
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        box = np.array(city.bounds, dtype=np.float64)
        edges, starts, bboxes = city.edges, city.building_edge_start, city.building_bboxes
        self.si.setStateValidityChecker(
            lambda s: _point_free(s[0], s[1], box, edges, starts, bboxes)
        )
        self.validator = _ExactMotionValidator(self.si, city)
        self.si.setMotionValidator(self.validator)
        self.si.setup()
        self.pdef = ob.ProblemDefinition(self.si)
        self.start = self.space.allocState()
        self.goal = self.space.allocState()
        self.ptc = ob.plannerNonTerminatingCondition()
        self.config = config
        self.iterations = 0  # RRT iterations of the last query

    def new_planner(self, seed: int) -> Any:
        """Seed OMPL's global RNG, then build the RRT (only later RNGs see the seed)."""
        ou.RNG.setSeed(seed)
        rrt = og.RRT(self.si)
        rrt.setRange(self.config.range)
        rrt.setGoalBias(self.config.goal_bias)
        rrt.setProblemDefinition(self.pdef)
        rrt.setup()
        return rrt

    def solve(self, rrt: Any, start: np.ndarray, goal: np.ndarray, budget: int) -> np.ndarray:
        """One query; raw path (k, 2), or an empty array when ``budget`` iterations ran out."""
        rrt.clear()
        self.pdef.clearSolutionPaths()
        self.pdef.clearStartStates()
        self.start[0], self.start[1] = float(start[0]), float(start[1])
        self.goal[0], self.goal[1] = float(goal[0]), float(goal[1])
        self.pdef.setStartAndGoalStates(self.start, self.goal, self.config.goal_tolerance)
        self.validator.left = budget
        try:
            rrt.solve(self.ptc)
        except _IterationCapReached:
            return np.empty((0, 2))
        finally:
            self.iterations = budget - max(self.validator.left, 0)
        if not self.pdef.hasExactSolution():
            return np.empty((0, 2))
        states = self.pdef.getSolutionPath().getStates()
        return np.array([(s[0], s[1]) for s in states], dtype=np.float64)

    def release(self) -> None:
        for name in ("ptc", "goal", "start", "pdef", "validator", "si", "space"):
            self.__dict__.pop(name, None)


_live_samplers: weakref.WeakSet[PathSampler] = weakref.WeakSet()


@atexit.register
def _release_all() -> None:
    """Free OMPL objects before interpreter shutdown (nanobind reports leaks otherwise)."""
    for sampler in list(_live_samplers):
        sampler._release_ompl()


# -- public sampler ------------------------------------------------------------------------------
class PathSampler:
    """Random collision-free paths at constant speed on a city map (see the module docstring).

    Parameters
    ----------
    city:
        A :class:`~pursuit_env.city.City` or anything :func:`~pursuit_env.city.load_city`
        accepts (``"bremen"``, a GeoJSON path).
    config:
        :class:`RRTConfig`; the paper's settings by default.

    Attributes
    ----------
    rejected_paths:
        RRT paths so far that could not be walked at constant speed and were planned again
        (module docstring, step 4).
    irregular_steps:
        Moves so far that are shorter than ``speed`` other than the last one into the goal
        (module docstring, step 4); 0 on Bremen.
    """

    def __init__(self, city: City | str, config: RRTConfig | None = None) -> None:
        self.city = load_city(city)
        self.config = RRTConfig() if config is None else config
        if not isinstance(self.config, RRTConfig):
            raise TypeError(f"config must be an RRTConfig, got {type(self.config).__name__}")
        self.irregular_steps = 0
        self.rejected_paths = 0
        self._ompl: _OmplContext | None = None
        self._init_scratch()

    def _init_scratch(self) -> None:
        self._bounds = np.array(self.city.bounds, dtype=np.float64)
        self._touches = np.empty(self.city.edges.shape[0] + 2)

    # -- pickling: OMPL objects stay out ------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        return {
            "city": self.city,
            "config": self.config,
            "irregular_steps": self.irregular_steps,
            "rejected_paths": self.rejected_paths,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.city = state["city"]
        self.config = state["config"]
        self.irregular_steps = state["irregular_steps"]
        self.rejected_paths = state["rejected_paths"]
        self._ompl = None
        self._init_scratch()

    def __repr__(self) -> str:
        return f"PathSampler(city={self.city.name!r}, config={self.config})"

    def _context(self) -> _OmplContext:
        if self._ompl is None:
            self._ompl = _OmplContext(self.city, self.config)
            _live_samplers.add(self)
        return self._ompl

    def _release_ompl(self) -> None:
        if self._ompl is not None:
            self._ompl.release()
            self._ompl = None

    # -- inputs ---------------------------------------------------------------------------------
    def _points(self, value: PointsLike, name: str) -> np.ndarray:
        """Landmark name(s) or coordinates -> float64 (n, 2); validated finite."""
        if isinstance(value, str):
            arr = self.city.landmark(value)[None, :]
        elif (
            isinstance(value, (list, tuple))
            and len(value) > 0
            and all(isinstance(v, str) for v in value)
        ):
            arr = np.array([self.city.landmark(v) for v in value], dtype=np.float64)
        else:
            try:
                arr = np.array(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"{name} must be a landmark name or (x, y) coordinates: {exc}"
                ) from None
            if arr.ndim == 1:
                arr = arr[None, :]
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise ValueError(f"{name} must have shape (2,) or (N, 2), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
            raise ValueError(f"{name}[{bad}] = {tuple(arr[bad])} contains NaN or inf")
        return arr

    def _check_free(self, pts: np.ndarray, name: str) -> None:
        city = self.city
        status = _points_status(
            pts, self._bounds, city.edges, city.building_edge_start, city.building_bboxes
        )
        if status.any():
            k = int(np.flatnonzero(status)[0])
            where = f"outside the bounds {city.bounds}" if status[k] == 1 else "inside a building"
            raise ValueError(
                f"{name}[{k}] = ({pts[k, 0]}, {pts[k, 1]}) is {where} of city {city.name!r}"
            )

    # -- sampling -------------------------------------------------------------------------------
    def sample(
        self,
        start: PointLike,
        goal: PointLike,
        n_steps: int | None = None,
        rng: RngLike = None,
    ) -> np.ndarray:
        """One path: float64 ``(n, 2)`` positions, one per time step, at constant speed.

        ``path[0] == start``; consecutive rows are joined by collision-free straight moves of
        length ``config.speed`` (to ~1e-9), except the last move into the goal and the hold.
        ``n_steps=None``: the path runs to the goal (last row == goal exactly).  ``n_steps=n``:
        exactly n rows, holding at the goal once reached, or ending short of it.

        ``start`` / ``goal``: a landmark name or ``(x, y)``.  ``rng``: a
        ``numpy.random.Generator`` (advanced), an int seed, or None (fresh entropy).  Equal to
        ``sample_many(start, goal, n_steps, rng)[0]``.

        Raises ``ValueError`` for NaN, out-of-bounds or in-building endpoints (before OMPL is
        touched) and :class:`PlanningError` when RRT finds no path within
        ``config.max_iterations`` iterations.
        """
        out = self.sample_many(start, goal, n_steps, rng)
        return out[0]

    def sample_many(
        self,
        starts: PointsLike,
        goals: PointsLike,
        n_steps: int | None = None,
        rng: RngLike = None,
    ) -> Any:
        """N paths in one call (one OMPL seeding, one RRT, ``clear()`` between queries).

        ``starts`` / ``goals``: ``(N, 2)`` arrays, ``(2,)`` points or landmark names (one or a
        list), broadcast against each other.  Returns a float64 array ``(N, n_steps, 2)``, or,
        with ``n_steps=None``, a list of N arrays ``(n_i, 2)`` each ending at its goal.  Path
        semantics as in :meth:`sample`.
        """
        if n_steps is not None:
            if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)):
                raise ValueError(f"n_steps must be an int or None, got {n_steps!r}")
            if n_steps < 1:
                raise ValueError(f"n_steps must be >= 1, got {n_steps}")
            n_steps = int(n_steps)
        a = self._points(starts, "start")
        b = self._points(goals, "goal")
        if len(a) != len(b):
            if len(a) == 1:
                a = np.repeat(a, len(b), axis=0)
            elif len(b) == 1:
                b = np.repeat(b, len(a), axis=0)
            else:
                raise ValueError(
                    f"starts and goals do not broadcast: {len(a)} starts, {len(b)} goals"
                )
        self._check_free(a, "start")
        self._check_free(b, "goal")
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        n = len(a)
        out: Any = [] if n_steps is None else np.empty((n, n_steps, 2))
        if n == 0:
            return out
        ctx = self._context()
        rrt = ctx.new_planner(int(gen.integers(1, _OMPL_SEED_HIGH)))
        try:
            for k in range(n):
                path = self._one_path(ctx, rrt, a[k], b[k], gen)
                if n_steps is None:
                    out.append(path)
                else:
                    m = min(len(path), n_steps)
                    out[k, :m] = path[:m]
                    out[k, m:] = path[m - 1]
        finally:
            del rrt
        return out

    def _one_path(
        self, ctx: _OmplContext, rrt: Any, start: np.ndarray, goal: np.ndarray, gen: Any
    ) -> np.ndarray:
        """Plan, shortcut, smooth and walk one path (module docstring, steps 1-4)."""
        walk, poly = self._walk_some_plan(ctx, rrt, start, goal, gen)
        if len(walk) > 0:
            return walk
        # every plan left the start where no move of length speed follows it (a narrow slot):
        # step out of the slot first, then plan from there
        city = self.city
        ok, x, y = _escape_move(
            start[0],
            start[1],
            goal[0],
            goal[1],
            self.config.speed,
            self._bounds,
            city.edges,
            city.building_edge_start,
            city.building_bboxes,
            self._touches,
        )
        if ok:
            first = np.array([x, y])
            rest, _ = self._walk_some_plan(ctx, rrt, first, goal, gen)
            if len(rest) > 0:
                return np.vstack([start[None, :], rest])
        walk, irregular = _walk_on_path(
            poly,
            self.config.speed,
            city.edges,
            city.building_edge_start,
            city.building_bboxes,
            self._touches,
        )
        self.irregular_steps += irregular
        return walk

    def _walk_some_plan(
        self, ctx: _OmplContext, rrt: Any, start: np.ndarray, goal: np.ndarray, gen: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``1 + _MAX_REPLANS`` plans until one can be walked: (walk or empty, polyline)."""
        cfg = self.config
        city = self.city
        edges, starts, bboxes = city.edges, city.building_edge_start, city.building_bboxes
        for _ in range(_MAX_REPLANS + 1):
            raw = self._plan(ctx, rrt, start, goal)
            u = gen.random(4 * len(raw))
            poly = _smooth_path(
                raw,
                u,
                cfg.shortcut,
                cfg.shortcut_range_ratio,
                cfg.smooth_iterations,
                cfg.smooth_fraction,
                edges,
                starts,
                bboxes,
            )
            walk = _walk(poly, cfg.speed, self._bounds, edges, starts, bboxes, self._touches)
            if len(walk) > 0:
                return walk, poly
            self.rejected_paths += 1
        return np.empty((0, 2)), poly

    def _plan(self, ctx: _OmplContext, rrt: Any, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Raw RRT path from start to exactly goal, within the iteration budget."""
        city = self.city
        edges, starts, bboxes = city.edges, city.building_edge_start, city.building_bboxes
        touches = self._touches
        if start[0] == goal[0] and start[1] == goal[1]:
            return np.array([start], dtype=np.float64)
        budget = self.config.max_iterations
        while budget > 0:
            raw = ctx.solve(rrt, start, goal, budget)
            budget -= ctx.iterations
            if len(raw) == 0:
                break
            raw[0] = start  # OMPL copies the start state; make it bit-exact
            path = _attach_goal(raw, goal[0], goal[1], edges, starts, bboxes, touches)
            if len(path) > 0:
                return path
        raise PlanningError(
            f"RRT found no path from ({start[0]}, {start[1]}) to ({goal[0]}, {goal[1]}) in "
            f"city {city.name!r} within max_iterations={self.config.max_iterations} iterations"
        )
