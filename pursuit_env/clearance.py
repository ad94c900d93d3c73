"""A city's signed clearance grid: the spatial index that lets the exact segment test answer
most segments with a few look-ups (:func:`clearance_grid`, :func:`clearance_at`,
:func:`grid_verdict`).

The grid covers the city's bounds with square cells.  A cell's value ``v`` is a lower bound on
the distance from every point of the cell to every building edge, with a sign:

* ``v > 0``: the cell is free (no point of it lies strictly inside a building), and no edge
  comes nearer than ``v`` to any point of it;
* ``v < 0``: the cell lies strictly inside a building, at least ``-v`` from every edge;
* ``v == 0``: no bound (the cell meets an edge or comes within the margin of one); also the
  value of every point outside the grid.

Two facts about a segment ``a b`` of length ``l`` follow, with ``va``, ``vb`` its ends' values:

* ``va < 0`` or ``vb < 0``: an end lies strictly inside a building, so the segment is
  **blocked**;
* ``va >= 0``, ``vb >= 0`` and ``va + vb > l``: the discs of radius ``va`` around ``a`` and
  ``vb`` around ``b`` cover the segment, meet no edge and contain a free end, so every point
  of the segment is free: the segment is **free**.

Otherwise the segment is halved, depth first from ``a``, up to ``BISECTIONS`` times.  A point
between the ends whose value is negative makes it blocked.  It is free once the discs of its
pieces' ends cover every piece (each piece's ``v0 + v1`` above its length): the union of the
discs is then one connected free region holding the whole segment.  A smallest piece that is
not covered leaves the segment to the exact test.  The points are ``a + t (b - a)`` for dyadic
``t``, computed in floating point: within ~1e-16 of the segment, far inside the margins below.

A value is the distance from the cell's centre to the nearest edge, less the half-diagonal of
the cell grown by a relative pad (so that a point the index arithmetic puts in a cell lies in
the grown cell) and less a relative margin, rounded toward zero to float32.  The pad and the
margin (``1e-9`` times the coordinates' magnitude) are far above the segment test's tolerances
(``1e-12``), so the grid's answers are the exact test's booleans, bit for bit; the tests
compare them on random, grazing, touching and collinear segments.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pursuit_env.kernel_cache import LEAF

__all__ = [
    "BISECTIONS",
    "CELLS",
    "FRAME_SIZE",
    "BLOCKED",
    "FREE",
    "UNKNOWN",
    "clearance_at",
    "clearance_grid",
    "empty_clearance",
    "grid_verdict",
    "grid_verdicts",
]

CELLS = 256  # cells along the longer side of the bounds (measured: results/README.md)
_REL = 1e-9  # relative pad of the cells and margin of the values (>> the segment test's EPS)
FRAME_SIZE = 5  # frame: (x0, y0, 1 / cell side, columns, rows)
BISECTIONS = 3  # grid_verdict halves a segment at most this often (measured: results/README.md)
_SMALLEST = 0.5**BISECTIONS  # the smallest piece, as a share of the segment (exact in binary)
if not 0 <= BISECTIONS <= 3:  # _bisect keeps one pending piece per level, in three slots
    raise ValueError(f"BISECTIONS must be 0 to 3, got {BISECTIONS}")

FREE = 0  # grid_verdict's answers
BLOCKED = 1
UNKNOWN = -1


def clearance_grid(
    edges: np.ndarray,
    starts: np.ndarray,
    bounds: tuple[float, float, float, float],
    cells: int = CELLS,
) -> tuple[np.ndarray, np.ndarray]:
    """The signed clearance grid of the buildings whose edges are ``edges`` (E, 4), building
    ``k`` owning ``edges[starts[k]:starts[k + 1]]`` (all its rings), over ``bounds`` (this
    module's docstring): ``(values, frame)``, values float32 ``(rows, columns)``, frame float64
    ``(x0, y0, 1 / side, columns, rows)``, both read-only.

    ``cells`` is the number of cells along the longer side of the bounds.  The caller
    (:func:`pursuit_env.city_arrays.city_arrays`) has checked that the bounds are finite and of
    positive area and the edges finite.
    """
    if cells < 1:
        raise ValueError(f"cells must be >= 1, got {cells}")
    x0, y0, x1, y1 = (float(v) for v in bounds)
    side = max(x1 - x0, y1 - y0) / cells
    nx = max(1, math.ceil((x1 - x0) / side))
    ny = max(1, math.ceil((y1 - y0) / side))
    scale = 1.0 + max(abs(x0), abs(y0), abs(x1), abs(y1))
    if edges.shape[0]:
        scale = max(scale, 1.0 + float(np.abs(edges).max()))
    values = _grid_values(edges, starts, x0, y0, side, nx, ny, _REL * scale)
    out = values.astype(np.float32)
    # round toward zero: a float32 value never promises more clearance than the float64 one
    wider = np.abs(out.astype(np.float64)) > np.abs(values)
    out[wider] = np.nextafter(out[wider], np.float32(0.0))
    frame = np.array([x0, y0, 1.0 / side, nx, ny], dtype=np.float64)
    out.setflags(write=False)
    frame.setflags(write=False)
    return out, frame


def _grid_values(
    edges: np.ndarray,
    starts: np.ndarray,
    x0: float,
    y0: float,
    side: float,
    nx: int,
    ny: int,
    rel: float,
) -> np.ndarray:
    """Each cell's signed bound: the distance from its centre to the nearest edge, less the
    half-diagonal of the cell grown by ``rel`` on every side, less the margin ``rel``; 0 where
    that is not above ``rel``.  The sign is the centre's: a centre that far from every edge is
    inside a building exactly when the ray-casting parity of some building says so.  Vectorized
    with numpy over all cells, one edge at a time (no kernel to compile on a first run)."""
    reach = 0.5 * math.sqrt(2.0) * (side + 2.0 * rel) + rel
    cx = (x0 + (np.arange(nx) + 0.5) * side)[None, :]
    cy = (y0 + (np.arange(ny) + 0.5) * side)[:, None]
    d2 = np.full((ny, nx), math.inf)
    inside = np.zeros((ny, nx), dtype=bool)
    for k in range(starts.shape[0] - 1):
        parity = np.zeros((ny, nx), dtype=bool)
        for ax, ay, bx, by in edges[starts[k] : starts[k + 1]]:
            dx, dy = bx - ax, by - ay
            den = dx * dx + dy * dy
            ex, ey = cx - ax, cy - ay  # (1, nx) and (ny, 1)
            if den == 0.0:
                np.minimum(d2, ex * ex + ey * ey, out=d2)
            else:
                t = (ex * (dx / den) + ey * (dy / den)).clip(0.0, 1.0)
                px = ex - t * dx
                py = ey - t * dy
                px *= px
                py *= py
                px += py
                np.minimum(d2, px, out=d2)
            cross = (ay > cy) != (by > cy)  # (ny, 1): the rows whose level the edge spans
            if cross.any():
                xint = ax + (cy - ay) * dx / np.where(cross, by - ay, 1.0)
                parity ^= cross & (cx < xint)
        inside |= parity
    v = np.sqrt(d2) - reach
    return np.where(v > rel, np.where(inside, -v, v), 0.0)


def empty_clearance() -> tuple[np.ndarray, np.ndarray]:
    """A grid of no cells: every look-up gives 0, so the exact test decides every segment."""
    values = np.zeros((0, 0), dtype=np.float32)
    frame = np.zeros(FRAME_SIZE, dtype=np.float64)
    values.setflags(write=False)
    frame.setflags(write=False)
    return values, frame


@numba.njit(**LEAF)
def clearance_at(x: float, y: float, values: np.ndarray, frame: np.ndarray) -> float:
    """The grid value of the cell holding (x, y); 0.0 outside the grid (and for NaN)."""
    u = (x - frame[0]) * frame[2]
    v = (y - frame[1]) * frame[2]
    if 0.0 <= u < frame[3] and 0.0 <= v < frame[4]:
        return float(values[int(v), int(u)])
    return 0.0


@numba.njit(**LEAF)
def grid_verdict(
    ax: float, ay: float, bx: float, by: float, values: np.ndarray, frame: np.ndarray
) -> int:
    """``BLOCKED`` (1), ``FREE`` (0) or ``UNKNOWN`` (-1) for the segment a-b from the grid
    values of its ends and, where they do not decide, of points between them (this module's
    docstring); the exact test's boolean wherever it is not ``UNKNOWN``."""
    va = clearance_at(ax, ay, values, frame)
    vb = clearance_at(bx, by, values, frame)
    if va < 0.0 or vb < 0.0:
        return BLOCKED
    dx, dy = bx - ax, by - ay
    l2 = dx * dx + dy * dy
    s = va + vb
    if s > 0.0 and l2 < s * s:
        return FREE
    return _bisect(ax, ay, dx, dy, l2, va, vb, values, frame)


@numba.njit(**LEAF)
def _bisect(
    ax: float,
    ay: float,
    dx: float,
    dy: float,
    l2: float,
    va: float,
    vb: float,
    values: np.ndarray,
    frame: np.ndarray,
) -> int:
    """The segment a + t (dx, dy), t in [0, 1], whose ends' discs do not cover it: halve it,
    depth first from a, at most ``BISECTIONS`` times.  A point whose value is negative makes it
    ``BLOCKED``; it is ``FREE`` once every piece ``[t0, t1]`` is covered by its ends' discs
    (``v0 + v1 > 0`` and ``(t1 - t0)^2 l2 < (v0 + v1)^2``); a piece of the smallest size that is
    not covered makes it ``UNKNOWN``.  Pending pieces' right ends (one per level) wait in
    ``p1..p3`` (positions) and ``w1..w3`` (values)."""
    t0, v0, t1, v1 = 0.0, va, 1.0, vb
    n = 0
    p1 = p2 = p3 = 0.0
    w1 = w2 = w3 = 0.0
    while True:
        s = v0 + v1
        h = t1 - t0
        if s > 0.0 and h * h * l2 < s * s:  # the piece is covered: on to the next
            if n == 0:
                return FREE
            t0, v0 = t1, v1
            if n == 1:
                t1, v1 = p1, w1
            elif n == 2:
                t1, v1 = p2, w2
            else:
                t1, v1 = p3, w3
            n -= 1
        elif h > _SMALLEST:  # halve it
            if n == 0:
                p1, w1 = t1, v1
            elif n == 1:
                p2, w2 = t1, v1
            else:
                p3, w3 = t1, v1
            n += 1
            t1 = 0.5 * (t0 + t1)
            v1 = clearance_at(ax + t1 * dx, ay + t1 * dy, values, frame)
            if v1 < 0.0:
                return BLOCKED
        else:
            return UNKNOWN


@numba.njit(cache=True)
def grid_verdicts(
    a: np.ndarray, b: np.ndarray, values: np.ndarray, frame: np.ndarray
) -> np.ndarray:
    """:func:`grid_verdict` of the segments ``a[i] -> b[i]`` ((n, 2) float64 each): int64 (n,)
    of ``FREE``, ``BLOCKED`` and ``UNKNOWN`` (for tests and benchmarks)."""
    out = np.empty(a.shape[0], dtype=np.int64)
    for i in range(a.shape[0]):
        out[i] = grid_verdict(a[i, 0], a[i, 1], b[i, 0], b[i, 1], values, frame)
    return out
