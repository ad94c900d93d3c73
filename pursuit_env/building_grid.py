"""A city's buildings by grid cell: the index that lets the exact segment test look only at the
buildings near a segment (:func:`building_grid`, :class:`BuildingGrid`, :func:`cell_of`).

The grid covers the city's bounds with ``CELLS`` cells along the longer side.  Each building is
listed in every cell that its bounding box meets (closed, with the cells of points outside the
bounds clamped to the border).  A segment's box meets a building's box only if the two boxes'
cell ranges meet (the cell of a coordinate never decreases as the coordinate grows), so the
buildings listed in the cells of a segment's box include every building whose box the scan's
own box test passes.  :func:`pursuit_env.geometry.segment_blocked` tests each of them once: in
the first cell, rows then columns, of the overlap of its cell range and the segment's.  The
answers are the scan's booleans (``tests/test_building_grid.py`` compares them).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from pursuit_env.kernel_cache import LEAF

__all__ = ["CELLS", "BuildingGrid", "building_grid", "cell_of", "empty_building_grid"]

CELLS = 16  # cells along the longer side of the bounds (measured: results/README.md)


class BuildingGrid(NamedTuple):
    """``frame`` float64 (x0, y0, 1 / cell side, columns, rows; columns 0 for no grid),
    ``start`` int64 (columns * rows + 1: cell c lists ``items[start[c]:start[c + 1]]``),
    ``items`` int64 (building indices, ascending within a cell) and ``cells`` int64
    ``(n_buildings, 4)``: each building's first and last column and row.  Read-only."""

    frame: np.ndarray
    start: np.ndarray
    items: np.ndarray
    cells: np.ndarray


@numba.njit(**LEAF)
def cell_of(v: float, lo: float, inv: float, n: int) -> int:
    """The cell (0 .. n - 1) of coordinate ``v`` on an axis starting at ``lo`` with cells of
    side 1 / ``inv``, clamped to the border; ``v`` must be finite.  Non-decreasing in ``v``."""
    u = (v - lo) * inv
    if u < 0.0:
        return 0
    if u >= n:
        return n - 1
    return int(u)


def _cells_of(v: np.ndarray, lo: float, inv: float, n: int) -> np.ndarray:
    """:func:`cell_of` of every value of ``v``, with the same arithmetic (numpy)."""
    u = (v - lo) * inv
    inside = np.clip(u, 0.0, n - 1).astype(np.int64)  # in range: truncation, as int()
    return np.where(u < 0.0, 0, np.where(u >= n, n - 1, inside))


def building_grid(
    bboxes: np.ndarray, bounds: tuple[float, float, float, float], cells: int = CELLS
) -> BuildingGrid:
    """The :class:`BuildingGrid` of buildings with boxes ``bboxes`` ``(n, 4)`` (x0, y0, x1,
    y1) over ``bounds`` (finite, of positive area: the caller has checked)."""
    if cells < 1:
        raise ValueError(f"cells must be >= 1, got {cells}")
    x0, y0, x1, y1 = (float(v) for v in bounds)
    side = max(x1 - x0, y1 - y0) / cells
    inv = 1.0 / side
    nx = max(1, int(np.ceil((x1 - x0) * inv)))
    ny = max(1, int(np.ceil((y1 - y0) * inv)))
    cx0 = _cells_of(bboxes[:, 0], x0, inv, nx)
    cy0 = _cells_of(bboxes[:, 1], y0, inv, ny)
    cx1 = _cells_of(bboxes[:, 2], x0, inv, nx)
    cy1 = _cells_of(bboxes[:, 3], y0, inv, ny)
    lists: list[list[int]] = [[] for _ in range(nx * ny)]
    for k in range(bboxes.shape[0]):
        for cy in range(cy0[k], cy1[k] + 1):
            for cx in range(cx0[k], cx1[k] + 1):
                lists[cy * nx + cx].append(k)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    start[1:] = np.cumsum([len(c) for c in lists])
    items = np.array([k for c in lists for k in c], dtype=np.int64)
    grid = BuildingGrid(
        np.array([x0, y0, inv, nx, ny], dtype=np.float64),
        start,
        items,
        np.ascontiguousarray(np.column_stack([cx0, cy0, cx1, cy1]), dtype=np.int64),
    )
    for a in grid:
        a.setflags(write=False)
    return grid


def empty_building_grid() -> BuildingGrid:
    """No grid (no columns): the segment test scans every building."""
    grid = BuildingGrid(
        np.zeros(5, dtype=np.float64),
        np.zeros(1, dtype=np.int64),
        np.zeros(0, dtype=np.int64),
        np.zeros((0, 4), dtype=np.int64),
    )
    for a in grid:
        a.setflags(write=False)
    return grid
