"""Arc length on polylines (compiled): cumulative lengths, the edge holding an arc length, the
point at an arc length.  Shared by the shortcut (:mod:`planners.paths.simplify`) and the walk
(:mod:`planners.paths.walk`).

A polyline is a float64 ``(m, 2)`` array of vertices; ``cum`` holds the arc length at each
vertex (``cum[0] == 0``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pursuit_env.kernel_cache import LEAF

__all__ = ["copy_rows", "cumulative", "locate", "point_at"]


@numba.njit(**LEAF)
def copy_rows(dst: np.ndarray, at: int, src: np.ndarray, lo: int, n: int) -> None:
    """``dst[at : at + n] = src[lo : lo + n]`` for 2-D arrays, element by element.  The kernels
    copy rows with this, never by array assignment: numba compiles an array assignment with a
    shape check whose error path alone costs seconds of compile time on a cold start."""
    for i in range(n):
        for j in range(src.shape[1]):
            dst[at + i, j] = src[lo + i, j]


@numba.njit(cache=True)
def cumulative(pts: np.ndarray) -> np.ndarray:
    """Arc length at each vertex of the polyline."""
    m = pts.shape[0]
    cum = np.zeros(m)
    for i in range(m - 1):
        cum[i + 1] = cum[i] + math.hypot(pts[i + 1, 0] - pts[i, 0], pts[i + 1, 1] - pts[i, 1])
    return cum


@numba.njit(**LEAF)
def locate(cum: np.ndarray, m: int, s: float) -> int:
    """Index i of the edge pts[i] -> pts[i + 1] holding arc length s (cum = cumulative lengths)."""
    lo, hi = 0, m - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if cum[mid] <= s:
            lo = mid
        else:
            hi = mid - 1
    return lo


@numba.njit(**LEAF)
def point_at(pts: np.ndarray, cum: np.ndarray, s: float) -> tuple[float, float]:
    """The point of the polyline at arc length s (on the edge :func:`locate` finds)."""
    m = pts.shape[0]
    j = locate(cum, m, s)
    seg = cum[j + 1] - cum[j]
    f = min(max((s - cum[j]) / seg, 0.0), 1.0) if seg > 0.0 else 0.0
    return (
        pts[j, 0] + f * (pts[j + 1, 0] - pts[j, 0]),
        pts[j, 1] + f * (pts[j + 1, 1] - pts[j, 1]),
    )
