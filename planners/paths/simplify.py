"""Steps 2-3 of :mod:`planners.rrt` for one path, compiled: OMPL's ``reduceVertices`` and a
``partialShortcutPath``-like pass (the shortcut, driven by given uniforms), then Chaikin-style
corner cutting (the smoothing), every new segment checked exactly.  :func:`smooth_path` runs
them; the rest are its parts.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planners.paths.polyline import copy_rows, locate
from pursuit_env.city_arrays import CityArrays
from pursuit_env.geometry import segment_free
from pursuit_env.kernel_cache import LEAF

__all__ = ["smooth_path"]


@numba.njit(**LEAF)
def _uniform_int(u: float, lo: int, hi: int) -> int:
    """Map a uniform in [0, 1) to an int in [lo, hi]."""
    k = lo + int(u * (hi - lo + 1))
    return hi if k > hi else k


@numba.njit(**LEAF)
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
                pts[k - shift, 0], pts[k - shift, 1] = pts[k, 0], pts[k, 1]
            m -= shift
    return m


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
    total = 0.0
    changed = True  # the arc lengths are recomputed only after the path changed
    for a in range(attempts):
        if m < 3:
            break
        if changed:
            cum[0] = 0.0
            for i in range(m - 1):
                cum[i + 1] = cum[i] + math.hypot(
                    pts[i + 1, 0] - pts[i, 0], pts[i + 1, 1] - pts[i, 1]
                )
            total = cum[m - 1]
            changed = False
        if total <= 0.0:
            break
        s1 = u[2 * a] * total
        s2 = s1 + (2.0 * u[2 * a + 1] - 1.0) * range_ratio * total
        s2 = min(max(s2, 0.0), total)
        if s1 > s2:
            s1, s2 = s2, s1
        i1 = locate(cum, m, s1)
        i2 = locate(cum, m, s2)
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
        copy_rows(tmp, 0, pts, 0, i1 + 1)
        n = i1 + 1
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
                tmp[n, 0], tmp[n, 1] = pts[k, 0], pts[k, 1]
                n += 1
        copy_rows(pts, 0, tmp, 0, n)
        m = n
        changed = True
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
    out[0, 0], out[0, 1] = pts[0, 0], pts[0, 1]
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
    out[n, 0], out[n, 1] = pts[m - 1, 0], pts[m - 1, 1]
    return out[: n + 1].copy()


# inline: typed into its caller, not a library of its own (planners/paths/batch.py)
@numba.njit(cache=True, inline="always")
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
    copy_rows(pts, 0, raw, 0, m)
    if shortcut:
        m = _reduce_vertices(pts, m, u[: 2 * attempts], attempts, range_ratio, ca)
        m = _partial_shortcut(pts, m, u[2 * attempts :], attempts, range_ratio, ca)
    path = pts[:m].copy()
    for _ in range(smooth_iterations):
        path = _cut_corners(path, smooth_fraction, ca)
    return path
