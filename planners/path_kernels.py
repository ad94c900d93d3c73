"""Compiled path kernels (numba, ``cache=True``): the RRT of OMPL's ``geometric::RRT``, the
shortcut / corner-cutting / constant-speed walk shared by both backends of
:class:`planners.rrt.PathSampler`, and the whole-batch pipeline of the compiled backend.

The steps are described in :mod:`planners.rrt`; this module holds their compiled code.  The
kernels whose names have no underscore are used by :mod:`planners.rrt` and
:mod:`planners.ompl_backend`; call them with the city's
:class:`~pursuit_env.city_arrays.CityArrays` (``city_arrays(city)``: its kernel arrays and the
segment test's scratch) and ``bounds = (x0, y0, x1, y1)``.

The compiled RRT (:func:`rrt_query`) follows OMPL's ``geometric::RRT::solve`` (``RRT.cpp``)
step by step:

* the tree starts with the start state (OMPL: ``pis_.nextStart()``, added to ``nn_``);
* every iteration draws one uniform ``u`` and samples the goal state itself when
  ``u < goal_bias`` (OMPL: ``rng_.uniform01() < goalBias_`` then ``GoalState::sampleGoal``, a
  copy of the goal); otherwise a uniform state in the bounds, x then y, each
  ``(high - low) * uniform01() + low`` (OMPL: ``RealVectorStateSampler::sampleUniform``);
* the nearest tree node by Euclidean distance, exactly (OMPL: ``nn_->nearest``, GNAT, exact;
  we scan all nodes, through a uniform grid of cells of side ``range`` once the tree has
  ``_GRID_FROM`` nodes, and keep the first of equal distances, a tie OMPL may break
  otherwise);
* ``d`` = distance(nearest, sample); when ``d > range`` the new state is
  ``nearest + (sample - nearest) * (range / d)`` (OMPL: ``interpolate(..., maxDistance_ / d)``),
  else the sample itself, also when ``d == 0`` (then a duplicate node, as in OMPL);
* one motion check nearest -> new state (OMPL: ``si_->checkMotion``, our exact segment test,
  the same one the OMPL backend's motion validator calls); an invalid extension adds nothing
  and the iteration ends (OMPL the same);
* a valid one adds the node with the nearest as its parent; the goal is satisfied when its
  distance to the goal is ``<= goal_tolerance`` (OMPL: ``GoalRegion::isSatisfied``,
  ``distanceGoal(st) <= threshold_`` with ``GoalState::distanceGoal`` = distance to the goal
  state); only added nodes are tested, never the start (OMPL the same);
* the solution is the chain of parents from that node back to the root, reversed (OMPL's
  ``mpath``); the iteration cap counts motion checks, as the OMPL backend's validator does.

Random numbers: xoshiro256** with its state in a ``uint64[4]`` array, seeded by SplitMix64 from a
64-bit seed and a stream number (plan k of a batch uses stream k); no global RNG, so the same
seed gives the same numbers in any process.
"""

from __future__ import annotations

import contextlib
import math
import sys
from typing import Any

import numba
import numpy as np
from numba.core import event as _numba_event

from pursuit_env.city_arrays import CityArrays, segment_blocked, with_scratch
from pursuit_env.geometry import point_strictly_inside

__all__ = [
    "MAX_REPLANS",
    "announce_compile",
    "attach_goal",
    "escape_move",
    "pad_paths",
    "plan_path",
    "point_free",
    "points_status",
    "raw_batch",
    "rrt_query",
    "sample_batch",
    "sample_padded",
    "seed_stream",
    "segment_free",
    "smooth_batch",
    "smooth_path",
    "uniform01",
    "next_u64",
    "walk_on_path",
    "walk_batch",
    "walk_path",
]


# -- first-call compile notice ---------------------------------------------------------------------
COMPILE_NOTICE = "compiling planner kernels (first run only)…"
_announced = False


class _CompileNotice(_numba_event.Listener):
    """Prints :data:`COMPILE_NOTICE` to stderr once per process when numba actually compiles
    (numba fires ``numba:compile`` only after its on-disk cache missed), on a line of its own
    while tqdm progress bars are drawn, and tells those bars: while numba compiles, their
    postfix says so, and a bar that has not moved yet starts its clock when compiling ends.

    The line: through ``tqdm.write`` where this process draws bars (it clears them and draws
    them again below the line); else, on a terminal, after a carriage return and an erase to
    the end of the line (a bar that another process, the pool's parent, has drawn on the
    current line is overwritten, not glued to); else, in a worker process, after a newline.
    """

    POSTFIX = "compiling kernels…"

    def __init__(self) -> None:
        self._depth = 0  # compiles nest (a kernel compiles the kernels it calls)
        self._bars: list[tuple[Any, Any]] = []  # (bar, its postfix before) while compiling

    @staticmethod
    def _live_bars() -> list[Any]:
        tqdm_module = sys.modules.get("tqdm")  # bars exist only where tqdm was imported
        if tqdm_module is None:
            return []
        instances = getattr(getattr(tqdm_module, "tqdm", None), "_instances", ())
        return [bar for bar in list(instances) if not getattr(bar, "disable", True)]

    @staticmethod
    def _say(bars: list[Any]) -> None:
        if bars:
            sys.modules["tqdm"].tqdm.write(COMPILE_NOTICE, file=sys.stderr)
            sys.stderr.flush()
            return
        import multiprocessing

        stream = sys.stderr
        isatty = getattr(stream, "isatty", None)
        if callable(isatty) and isatty():
            lead = "\r\x1b[K"
        elif multiprocessing.parent_process() is not None:
            lead = "\n"
        else:
            lead = ""
        print(lead + COMPILE_NOTICE, file=stream, flush=True)

    def on_start(self, event: Any) -> None:
        global _announced
        self._depth += 1
        if self._depth > 1:
            return
        bars = self._live_bars()
        if not _announced:
            _announced = True
            self._say(bars)
        self._bars = [(bar, getattr(bar, "postfix", None)) for bar in bars]
        for bar, _ in self._bars:
            bar.set_postfix_str(self.POSTFIX, refresh=True)

    def on_end(self, event: Any) -> None:
        self._depth = max(self._depth - 1, 0)
        if self._depth:
            return
        bars, self._bars = self._bars, []
        for bar, postfix in bars:
            if getattr(bar, "disable", True):  # closed meanwhile
                continue
            bar.postfix = postfix
            if bar.n == 0:  # its clock starts now: the compile is not the first item's time
                bar.start_t = bar.last_print_t = bar._time()
            bar.refresh()


def announce_compile() -> Any:
    """Context manager (a no-op one): its first use registers :class:`_CompileNotice` for the
    rest of the process, so that from then on a numba compile (a cache miss) prints
    :data:`COMPILE_NOTICE` to stderr, once per process, and shows on the progress bars while
    it lasts; the compiles of the first call and of the kernels later calls meet first (a
    level-1 chaser's first decisions compile for tens of seconds after its first path sample)
    are all seen.  numba calls the listener only when it compiles, so the hot path pays
    nothing for it."""
    global _listening, _notice
    if _listening:
        _listening = False
        _notice = _CompileNotice()
        _numba_event.register("numba:compile", _notice)
    return contextlib.nullcontext()


_listening = True
_notice: _CompileNotice | None = None  # the registered listener (tests unregister it)


# -- compiled geometry ---------------------------------------------------------------------------
@numba.njit(cache=True)
def segment_free(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    ca: CityArrays,
) -> bool:
    """Exact: the segment a-b has no point strictly inside a building."""
    return not segment_blocked(ax, ay, bx, by, ca)


@numba.njit(cache=True)
def _in_box(x: float, y: float, bounds: np.ndarray) -> bool:
    return bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]


@numba.njit(cache=True)
def point_free(
    x: float,
    y: float,
    bounds: np.ndarray,
    ca: CityArrays,
) -> bool:
    """Inside the closed bounds and not strictly inside a building."""
    if not _in_box(x, y, bounds):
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
        if not _in_box(x, y, bounds):
            out[i] = 1
        elif not point_free(x, y, bounds, ca):
            out[i] = 2
    return out


@numba.njit(cache=True)
def attach_goal(
    raw: np.ndarray,
    gx: float,
    gy: float,
    ca: CityArrays,
) -> np.ndarray:
    """End the RRT path exactly at the goal through a free segment.

    RRT stops within the goal tolerance; join the goal to the last vertex that sees it (the last
    one unless that segment clips a corner).  Returns an empty array when no vertex sees it.
    """
    n = raw.shape[0]
    if raw[n - 1, 0] == gx and raw[n - 1, 1] == gy:
        return raw.copy()
    for k in range(n - 1, -1, -1):
        if segment_free(raw[k, 0], raw[k, 1], gx, gy, ca):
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
    ca: CityArrays,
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
        if segment_free(pts[p1, 0], pts[p1, 1], pts[p2, 0], pts[p2, 1], ca):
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
    ca: CityArrays,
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
        if not segment_free(ax, ay, bx, by, ca):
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
    ca: CityArrays,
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
                if segment_free(qx, qy, rx, ry, ca):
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
MAX_REPLANS = 10  # RRT paths rejected as not walkable before the fallback walk


@numba.njit(cache=True)
def _chord_ok(
    x: float,
    y: float,
    px: float,
    py: float,
    bounds: np.ndarray,
    ca: CityArrays,
) -> bool:
    return _in_box(px, py, bounds) and segment_free(x, y, px, py, ca)


@numba.njit(cache=True)
def _bisect_free(
    x: float,
    y: float,
    blocked: float,
    free: float,
    speed: float,
    bounds: np.ndarray,
    ca: CityArrays,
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
            ca,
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
    ca: CityArrays,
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
                ca,
            ):
                return True, _bisect_free(x, y, ang - sgn * step, ang, speed, bounds, ca)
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
    ca: CityArrays,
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
            ca,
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
            angs[n_ang] = _bisect_free(x, y, a_free + outward * step, a_free, speed, bounds, ca)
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
def walk_path(
    pts: np.ndarray,
    speed: float,
    bounds: np.ndarray,
    ca: CityArrays,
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
                qx, qy = _point_at(pts, cum, s_exit)
            else:
                qx, qy = gx, gy
            s_hi = min(max(s_exit, s_cur + 2.0 * speed) if s_exit >= 0.0 else total, total)
            theta0 = math.atan2(qy - y, qx - x)
            if phase[depth] == 0:  # the plain resampling: where the path leaves the circle
                phase[depth] = 1
                if s_exit >= 0.0 and segment_free(x, y, qx, qy, ca):
                    depth += 1
                    pos[depth, 0], pos[depth, 1] = qx, qy
                    arc[depth] = s_exit
                    phase[depth] = 0
                    continue
            if phase[depth] == 1:  # the free chord closest in direction
                phase[depth] = 2
                ok, ang = _nearest_free_direction(x, y, theta0, speed, bounds, ca)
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
                    ca,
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
    for d in range(_N_DIRECTIONS):
        ang = d * 2.0 * math.pi / _N_DIRECTIONS
        px, py = x + speed * math.cos(ang), y + speed * math.sin(ang)
        if _chord_ok(x, y, px, py, bounds, ca):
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
    cum = _cumulative(pts)
    gx, gy = pts[m - 1, 0], pts[m - 1, 1]
    out = np.empty((int(cum[m - 1] / speed) + m + 2, 2))
    out[0] = pts[0]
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
            qx, qy = _point_at(pts, cum, s_exit)
            ok = segment_free(x, y, qx, qy, ca)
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
def smooth_path(
    raw: np.ndarray,
    u: np.ndarray,
    shortcut: bool,
    range_ratio: float,
    smooth_iterations: int,
    smooth_fraction: float,
    ca: CityArrays,
) -> np.ndarray:
    """Steps 2-3 for one path that already ends at the goal; ``u`` holds 4 * len(raw) uniforms."""
    m = raw.shape[0]
    attempts = m
    pts = np.empty((m + 2 * attempts + 2, 2))
    pts[:m] = raw
    if shortcut:
        m = _reduce_vertices(pts, m, u[: 2 * attempts], attempts, range_ratio, ca)
        m = _partial_shortcut(pts, m, u[2 * attempts :], attempts, range_ratio, ca)
    path = pts[:m].copy()
    for _ in range(smooth_iterations):
        path = _cut_corners(path, smooth_fraction, ca)
    return path


# -- random numbers: xoshiro256** (explicit state) -------------------------------------------------
@numba.njit(cache=True, inline="always")
def _rotl(x: Any, k: int) -> Any:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@numba.njit(cache=True)
def _splitmix64(x: Any) -> tuple[Any, Any]:
    x = x + np.uint64(0x9E3779B97F4A7C15)
    z = x
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x, z ^ (z >> np.uint64(31))


@numba.njit(cache=True)
def seed_stream(state: np.ndarray, seed: Any, stream: Any) -> None:
    """Fill the xoshiro256** state ``uint64[4]`` from (seed, stream) with SplitMix64."""
    _, mixed = _splitmix64(np.uint64(stream))
    x = np.uint64(seed) ^ mixed
    for i in range(4):
        x, z = _splitmix64(x)
        state[i] = z


@numba.njit(cache=True)
def next_u64(s: np.ndarray) -> Any:
    """Next output of xoshiro256** (Blackman & Vigna), advancing the state ``s`` in place."""
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@numba.njit(cache=True)
def uniform01(s: np.ndarray) -> float:
    """A double uniform in [0, 1): the top 53 bits of :func:`next_u64`."""
    return float(next_u64(s) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


# -- the compiled RRT ------------------------------------------------------------------------------
_GRID_FROM = 128  # tree size from which the nearest-node search uses the grid (below: a scan)
_CELL = 1.0  # grid cell side, in units of the RRT range


@numba.njit(cache=True)
def _cell(x: float, lo: float, size: float, n: int) -> int:
    c = int((x - lo) / size)
    return 0 if c < 0 else (n - 1 if c >= n else c)


@numba.njit(cache=True)
def _grid_nearest(
    rx: float,
    ry: float,
    nodes: np.ndarray,
    head: np.ndarray,
    nxt: np.ndarray,
    lox: float,
    loy: float,
    size: float,
    gw: int,
    gh: int,
) -> int:
    """Exact nearest node to (rx, ry) (smallest index among equal distances, as the scan):
    rings of grid cells around the query's cell until no unvisited cell can hold a nearer
    node (the distance to the visited block's border, less 1e-12, exceeds the best)."""
    cx = _cell(rx, lox, size, gw)
    cy = _cell(ry, loy, size, gh)
    best = math.inf
    k = -1
    ring = 0
    while True:
        for q in range(8 * ring if ring > 0 else 1):
            # the 8 * ring cells at Chebyshev distance `ring`: four sides of 2 * ring cells
            if ring == 0:
                x, y = cx, cy
            else:
                side = q // (2 * ring)
                off = q % (2 * ring)
                if side == 0:
                    x, y = cx - ring + off, cy - ring
                elif side == 1:
                    x, y = cx + ring, cy - ring + off
                elif side == 2:
                    x, y = cx + ring - off, cy + ring
                else:
                    x, y = cx - ring, cy + ring - off
            if x < 0 or x >= gw or y < 0 or y >= gh:
                continue
            i = head[y * gw + x]
            while i >= 0:
                dx = nodes[i, 0] - rx
                dy = nodes[i, 1] - ry
                d2 = dx * dx + dy * dy
                if d2 < best or (d2 == best and i < k):
                    best = d2
                    k = i
                i = nxt[i]
        bound = math.inf
        if cx - ring > 0:
            bound = min(bound, rx - (lox + (cx - ring) * size))
        if cx + ring < gw - 1:
            bound = min(bound, lox + (cx + ring + 1) * size - rx)
        if cy - ring > 0:
            bound = min(bound, ry - (loy + (cy - ring) * size))
        if cy + ring < gh - 1:
            bound = min(bound, loy + (cy + ring + 1) * size - ry)
        if bound == math.inf:
            return k
        bound -= 1e-12
        if k >= 0 and bound > 0.0 and best < bound * bound:
            return k
        ring += 1


@numba.njit(cache=True)
def rrt_query(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    budget: int,
    bounds: np.ndarray,
    step: float,
    goal_bias: float,
    tolerance: float,
    ca: CityArrays,
    state: np.ndarray,
) -> tuple[np.ndarray, int]:
    """One RRT query as OMPL's ``RRT::solve`` (module docstring), at most ``budget`` motion
    checks.  Returns (path from the start to the node within ``tolerance`` of the goal, motion
    checks made); the path is empty when the budget ran out.

    The nearest node is found by a scan of all nodes while the tree is small, then by a
    uniform grid of cells of side ``range`` (the same node: exact, same tie rule)."""
    cap = 256
    nodes = np.empty((cap, 2))
    parent = np.empty(cap, dtype=np.int64)
    nxt = np.empty(cap, dtype=np.int64)
    nodes[0, 0], nodes[0, 1] = sx, sy
    parent[0] = -1
    n = 1
    lox, loy, hix, hiy = bounds[0], bounds[1], bounds[2], bounds[3]
    size = step * _CELL
    gw = max(1, min(1024, int(math.ceil((hix - lox) / size))))
    gh = max(1, min(1024, int(math.ceil((hiy - loy) / size))))
    size = max((hix - lox) / gw, (hiy - loy) / gh)
    head = np.empty(0, dtype=np.int64)
    it = 0
    while it < budget:
        if uniform01(state) < goal_bias:
            rx, ry = gx, gy
        else:
            rx = (hix - lox) * uniform01(state) + lox
            ry = (hiy - loy) * uniform01(state) + loy
        if n < _GRID_FROM:
            best = math.inf
            k = 0
            for i in range(n):
                dx = nodes[i, 0] - rx
                dy = nodes[i, 1] - ry
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best = d2
                    k = i
        else:
            if head.shape[0] == 0:  # the tree got big: index it
                head = np.full(gw * gh, -1, dtype=np.int64)
                for i in range(n):
                    c = _cell(nodes[i, 1], loy, size, gh) * gw + _cell(nodes[i, 0], lox, size, gw)
                    nxt[i] = head[c]
                    head[c] = i
            k = _grid_nearest(rx, ry, nodes, head, nxt, lox, loy, size, gw, gh)
        nx, ny = nodes[k, 0], nodes[k, 1]
        d = math.sqrt((nx - rx) * (nx - rx) + (ny - ry) * (ny - ry))
        if d > step:
            t = step / d
            x = nx + (rx - nx) * t
            y = ny + (ry - ny) * t
        else:
            x, y = rx, ry
        it += 1
        if not segment_free(nx, ny, x, y, ca):
            continue
        if n == cap:
            cap *= 2
            grown = np.empty((cap, 2))
            grown[:n] = nodes[:n]
            nodes = grown
            grown_p = np.empty(cap, dtype=np.int64)
            grown_p[:n] = parent[:n]
            parent = grown_p
            grown_n = np.empty(cap, dtype=np.int64)
            grown_n[:n] = nxt[:n]
            nxt = grown_n
        nodes[n, 0], nodes[n, 1] = x, y
        parent[n] = k
        if head.shape[0] > 0:
            c = _cell(y, loy, size, gh) * gw + _cell(x, lox, size, gw)
            nxt[n] = head[c]
            head[c] = n
        n += 1
        if math.sqrt((x - gx) * (x - gx) + (y - gy) * (y - gy)) <= tolerance:
            length = 0
            j = n - 1
            while j >= 0:
                length += 1
                j = parent[j]
            path = np.empty((length, 2))
            j = n - 1
            for q in range(length - 1, -1, -1):
                path[q, 0], path[q, 1] = nodes[j, 0], nodes[j, 1]
                j = parent[j]
            return path, it
    return np.empty((0, 2)), it


@numba.njit(cache=True)
def plan_path(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    max_iterations: int,
    bounds: np.ndarray,
    step: float,
    goal_bias: float,
    tolerance: float,
    ca: CityArrays,
    state: np.ndarray,
) -> tuple[np.ndarray, int, bool]:
    """Raw RRT path from start to exactly the goal (step 1 of :mod:`planners.rrt`, as the OMPL
    backend's ``_plan``): queries until the goal attaches, within ``max_iterations`` motion
    checks in all.  Returns (path, motion checks, found)."""
    if sx == gx and sy == gy:
        single = np.empty((1, 2))
        single[0, 0], single[0, 1] = sx, sy
        return single, 0, True
    budget = max_iterations
    used = 0
    while budget > 0:
        raw, n_it = rrt_query(
            sx, sy, gx, gy, budget, bounds, step, goal_bias, tolerance, ca, state,
        )  # fmt: skip
        budget -= n_it
        used += n_it
        if raw.shape[0] == 0:
            break
        path = attach_goal(raw, gx, gy, ca)
        if path.shape[0] > 0:
            return path, used, True
    return np.empty((0, 2)), used, False


@numba.njit(cache=True)
def _walk_some_plan(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
    state: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int, bool]:
    """Up to ``1 + MAX_REPLANS`` plans until one can be walked (the OMPL backend's
    ``_walk_some_plan``): (walk or empty, last smoothed polyline, rejected plans, found)."""
    step, goal_bias, tolerance, speed, ratio, fraction = (
        params[0], params[1], params[2], params[3], params[4], params[5],
    )  # fmt: skip
    max_iterations, shortcut, smooth_iterations = iparams[0], iparams[1] != 0, iparams[2]
    rejected = 0
    poly = np.empty((0, 2))
    for _ in range(MAX_REPLANS + 1):
        raw, _, found = plan_path(
            sx, sy, gx, gy, max_iterations, bounds, step, goal_bias, tolerance, ca, state,
        )  # fmt: skip
        if not found:
            return np.empty((0, 2)), poly, rejected, False
        u = np.empty(4 * raw.shape[0])
        for i in range(u.shape[0]):
            u[i] = uniform01(state)
        poly = smooth_path(raw, u, shortcut, ratio, smooth_iterations, fraction, ca)
        w = walk_path(poly, speed, bounds, ca)
        if w.shape[0] > 0:
            return w, poly, rejected, True
        rejected += 1
    return np.empty((0, 2)), poly, rejected, True


@numba.njit(cache=True)
def _one_path(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
    state: np.ndarray,
) -> tuple[np.ndarray, int, int, bool]:
    """Plan, shortcut, smooth and walk one path (the OMPL backend's ``_one_path``):
    (walk, rejected plans, irregular steps, found)."""
    w, poly, rejected, found = _walk_some_plan(sx, sy, gx, gy, params, iparams, bounds, ca, state)
    if not found or w.shape[0] > 0:
        return w, rejected, 0, found
    ok, x, y = escape_move(sx, sy, gx, gy, params[3], bounds, ca)
    if ok:
        rest, _, rej2, found = _walk_some_plan(x, y, gx, gy, params, iparams, bounds, ca, state)
        rejected += rej2
        if not found:
            return rest, rejected, 0, False
        if rest.shape[0] > 0:
            out = np.empty((rest.shape[0] + 1, 2))
            out[0, 0], out[0, 1] = sx, sy
            out[1:] = rest
            return out, rejected, 0, True
    w, irregular = walk_on_path(poly, params[3], ca)
    return w, rejected, irregular, True


@numba.njit(cache=True)
def _append(flat: np.ndarray, used: int, path: np.ndarray) -> np.ndarray:
    """``flat`` with ``path`` written at row ``used`` (grown by doubling when full)."""
    need = used + path.shape[0]
    if need > flat.shape[0]:
        grown = np.empty((max(2 * flat.shape[0], need), 2))
        grown[:used] = flat[:used]
        flat = grown
    flat[used:need] = path
    return flat


@numba.njit(cache=True)
def sample_batch(
    a: np.ndarray,
    b: np.ndarray,
    seed: Any,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, np.ndarray, int, int, int]:
    """The compiled backend's whole pipeline for N start/goal pairs in one call.

    ``params`` = (range, goal_bias, goal_tolerance, speed, shortcut_range_ratio,
    smooth_fraction), ``iparams`` = (max_iterations, shortcut, smooth_iterations).  Plan k draws
    its random numbers from stream k of ``seed``.  Returns (positions of all walks stacked,
    offsets (N + 1), rejected plans, irregular steps, index of the first pair without a path
    or -1); the walks stop at that pair.
    """
    n = a.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    flat = np.empty((max(32 * n, 32), 2))
    state = np.empty(4, dtype=np.uint64)
    rejected = 0
    irregular = 0
    for k in range(n):
        seed_stream(state, seed, k)
        w, rej, irr, found = _one_path(
            a[k, 0], a[k, 1], b[k, 0], b[k, 1], params, iparams, bounds, ca, state,
        )  # fmt: skip
        rejected += rej
        irregular += irr
        if not found:
            return flat[: offsets[k]], offsets[: k + 1], rejected, irregular, k
        flat = _append(flat, offsets[k], w)
        offsets[k + 1] = offsets[k] + w.shape[0]
    return flat[: offsets[n]], offsets, rejected, irregular, -1


@numba.njit(cache=True, parallel=True)
def sample_padded(
    a: np.ndarray,
    b: np.ndarray,
    seed: Any,
    n_steps: int,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, int, int, int]:
    """:func:`sample_batch` followed by :func:`pad_paths` to ``n_steps`` rows, with the plans
    spread over numba's threads (``prange``).

    Plan k draws from stream k of ``seed`` and writes only row k, so the result is the same,
    bit for bit, for any number of threads, and equal to
    ``pad_paths(*sample_batch(...)[:2], n_steps)``.  Returns (paths ``(N, n_steps, 2)``,
    rejected plans, irregular steps, index of the first pair without a path or -1); the
    counts cover the pairs up to and including that one, as :func:`sample_batch`'s.
    """
    n = a.shape[0]
    out = np.empty((n, n_steps, 2))
    rej = np.zeros(n, dtype=np.int64)
    irr = np.zeros(n, dtype=np.int64)
    found = np.zeros(n, dtype=np.bool_)
    for k in numba.prange(n):
        state = np.empty(4, dtype=np.uint64)
        own = with_scratch(ca)  # the segment test's scratch, one per plan (thread-safe)
        seed_stream(state, seed, k)
        w, r, i, ok = _one_path(
            a[k, 0], a[k, 1], b[k, 0], b[k, 1], params, iparams, bounds, own, state,
        )  # fmt: skip
        rej[k] = r
        irr[k] = i
        found[k] = ok
        if ok:
            m = min(w.shape[0], n_steps)
            for t in range(m):
                out[k, t, 0], out[k, t, 1] = w[t, 0], w[t, 1]
            for t in range(m, n_steps):
                out[k, t, 0], out[k, t, 1] = w[w.shape[0] - 1, 0], w[w.shape[0] - 1, 1]
    failed = -1
    for k in range(n):
        if not found[k]:
            failed = k
            break
    last = n if failed < 0 else failed + 1
    return out, int(rej[:last].sum()), int(irr[:last].sum()), failed


@numba.njit(cache=True)
def raw_batch(
    a: np.ndarray,
    b: np.ndarray,
    seed: Any,
    params: np.ndarray,
    iparams: np.ndarray,
    bounds: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Step 1 only (raw RRT paths ending exactly at the goal) for N pairs, with the same
    seeding as :func:`sample_batch` (so plan k's path is the first RRT path behind
    ``sample_batch``'s walk k).  Returns (paths stacked, offsets, motion checks per plan, index
    of the first pair without a path or -1)."""
    n = a.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    iterations = np.zeros(n, dtype=np.int64)
    flat = np.empty((max(32 * n, 32), 2))
    state = np.empty(4, dtype=np.uint64)
    for k in range(n):
        seed_stream(state, seed, k)
        raw, used, found = plan_path(
            a[k, 0], a[k, 1], b[k, 0], b[k, 1], iparams[0], bounds, params[0], params[1],
            params[2], ca, state,
        )  # fmt: skip
        iterations[k] = used
        if not found:
            return flat[: offsets[k]], offsets[: k + 1], iterations[:k], k
        flat = _append(flat, offsets[k], raw)
        offsets[k + 1] = offsets[k] + raw.shape[0]
    return flat[: offsets[n]], offsets, iterations, -1


@numba.njit(cache=True)
def smooth_batch(
    flat: np.ndarray,
    offsets: np.ndarray,
    seed: Any,
    params: np.ndarray,
    iparams: np.ndarray,
    ca: CityArrays,
) -> tuple[np.ndarray, np.ndarray]:
    """Step 2-3 alone (shortcut and smoothing) for the raw paths ``flat[offsets[k]:offsets[k +
    1]]`` (as :func:`raw_batch` returns them), uniforms from stream k of ``seed``: the smoothed
    polylines stacked, and their offsets.  For the benchmark's stage breakdown."""
    n = offsets.shape[0] - 1
    out_off = np.zeros(n + 1, dtype=np.int64)
    out = np.empty((max(flat.shape[0], 32), 2))
    state = np.empty(4, dtype=np.uint64)
    for k in range(n):
        seed_stream(state, seed, k)
        raw = flat[offsets[k] : offsets[k + 1]]
        u = np.empty(4 * raw.shape[0])
        for i in range(u.shape[0]):
            u[i] = uniform01(state)
        poly = smooth_path(raw, u, iparams[1] != 0, params[4], iparams[2], params[5], ca)
        out = _append(out, out_off[k], poly)
        out_off[k + 1] = out_off[k] + poly.shape[0]
    return out[: out_off[n]], out_off


@numba.njit(cache=True)
def walk_batch(
    flat: np.ndarray,
    offsets: np.ndarray,
    speed: float,
    bounds: np.ndarray,
    ca: CityArrays,
) -> int:
    """Step 4 alone (the constant-speed walk) of the polylines ``flat[offsets[k]:offsets[k +
    1]]``; returns how many could be walked.  For the benchmark's stage breakdown."""
    walked = 0
    for k in range(offsets.shape[0] - 1):
        w = walk_path(flat[offsets[k] : offsets[k + 1]], speed, bounds, ca)
        walked += w.shape[0] > 0
    return walked


@numba.njit(cache=True)
def pad_paths(flat: np.ndarray, offsets: np.ndarray, n_steps: int) -> np.ndarray:
    """(N, n_steps, 2): path k = ``flat[offsets[k]:offsets[k + 1]]`` cut to n_steps rows or
    held at its last row."""
    n = offsets.shape[0] - 1
    out = np.empty((n, n_steps, 2))
    for k in range(n):
        lo, hi = offsets[k], offsets[k + 1]
        m = min(hi - lo, n_steps)
        for t in range(m):
            out[k, t, 0], out[k, t, 1] = flat[lo + t, 0], flat[lo + t, 1]
        for t in range(m, n_steps):
            out[k, t, 0], out[k, t, 1] = flat[hi - 1, 0], flat[hi - 1, 1]
    return out
