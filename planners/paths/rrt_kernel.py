"""Step 1 of :mod:`planners.rrt`, compiled: one RRT query (:func:`rrt_query`), the goal
attached exactly (:func:`attach_goal`), and queries until it attaches (:func:`plan_path`).

The compiled RRT follows OMPL's ``geometric::RRT::solve`` (``RRT.cpp``) step by step:

* the tree starts with the start state (OMPL: ``pis_.nextStart()``, added to ``nn_``);
* every iteration draws one uniform ``u`` and samples the goal state itself when
  ``u < goal_bias`` (OMPL: ``rng_.uniform01() < goalBias_`` then ``GoalState::sampleGoal``, a
  copy of the goal); otherwise a uniform state in the bounds, x then y, each
  ``(high - low) * uniform01() + low`` (OMPL: ``RealVectorStateSampler::sampleUniform``);
* the nearest tree node by Euclidean distance, exactly (OMPL: ``nn_->nearest``, GNAT, exact;
  we scan all nodes, through a uniform grid of cells of side ``_CELL * range`` once the tree
  has ``_GRID_FROM`` nodes, and keep the first of equal distances, a tie OMPL may break
  otherwise);
* for a goal sample the nearest node is the nearest node to the goal, kept up to date as nodes
  are added (the node a scan would find: only a strictly nearer node replaces it);
* ``d`` = distance(nearest, sample); when ``d > range`` the new state is
  ``nearest + (sample - nearest) * (range / d)`` (OMPL: ``interpolate(..., maxDistance_ / d)``),
  else the sample itself, also when ``d == 0`` (then a duplicate node, as in OMPL);
* one motion check nearest -> new state (OMPL: ``si_->checkMotion``, our exact segment test,
  the same one the OMPL backend's motion validator calls); an invalid extension adds nothing
  and the iteration ends (OMPL the same).  A goal sample whose nearest node's extension toward
  the goal was already found invalid would check the same segment again: it is not checked
  again, the answer is known (about a fifth of the motion checks on Bremen);
* a valid one adds the node with the nearest as its parent; the goal is satisfied when its
  distance to the goal is ``<= goal_tolerance`` (OMPL: ``GoalRegion::isSatisfied``,
  ``distanceGoal(st) <= threshold_`` with ``GoalState::distanceGoal`` = distance to the goal
  state); only added nodes are tested, never the start (OMPL the same);
* the solution is the chain of parents from that node back to the root, reversed (OMPL's
  ``mpath``); the iteration cap counts motion checks, as the OMPL backend's validator does.

Random numbers come from the caller's xoshiro256** state (:mod:`planners.paths.rng`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from planners.paths.polyline import copy_rows
from planners.paths.rng import uniform01
from pursuit_env.city_arrays import CityArrays
from pursuit_env.geometry import segment_free
from pursuit_env.kernel_cache import LEAF

__all__ = ["RRTParams", "attach_goal", "plan_path", "rrt_query"]


class RRTParams(NamedTuple):
    """The RRT's settings for the kernels, one value: ``step`` (``RRTConfig.range``, the
    longest tree edge), ``goal_bias`` and ``tolerance`` (``RRTConfig.goal_tolerance``)."""

    step: float
    goal_bias: float
    tolerance: float


_GRID_FROM = 256  # tree size from which the nearest-node search uses the grid (below: a scan)
_SCAN_WIDE = 24  # tree size from which the scan runs in three passes (_scan_nearest)
_CELL = 2.0  # grid cell side, in units of the RRT range (chosen by measurement: results/README.md)


class _Grid(NamedTuple):
    """The nearest-node grid of one query: lower corner (lox, loy), cell side ``size``, ``gw``
    by ``gh`` cells."""

    lox: float
    loy: float
    size: float
    gw: int
    gh: int


@numba.njit(**LEAF)
def _cell(x: float, lo: float, size: float, n: int) -> int:
    c = int((x - lo) / size)
    return 0 if c < 0 else (n - 1 if c >= n else c)


@numba.njit(**LEAF)
def _cell_nearest(
    rx: float,
    ry: float,
    nodes: np.ndarray,
    first: int,
    nxt: np.ndarray,
    best: float,
    k: int,
) -> tuple[float, int]:
    """(best, k) after the nodes of one cell's list (from node ``first``): the smallest
    squared distance to (rx, ry), the smallest index among equal ones."""
    i = first
    while i >= 0:
        dx = nodes[i, 0] - rx
        dy = nodes[i, 1] - ry
        d2 = dx * dx + dy * dy
        if d2 < best or (d2 == best and i < k):
            best = d2
            k = i
        i = nxt[i]
    return best, k


@numba.njit(**LEAF)
def _grid_nearest(
    rx: float,
    ry: float,
    nodes: np.ndarray,
    head: np.ndarray,
    nxt: np.ndarray,
    grid: _Grid,
) -> int:
    """Exact nearest node to (rx, ry) (smallest index among equal distances, as the scan):
    rings of grid cells around the query's cell until no unvisited cell can hold a nearer
    node (the distance to the visited block's border, less 1e-12, exceeds the best).  The
    minimum of (distance, index) does not depend on the order the cells are visited in: a ring
    is its two rows, then its two columns between them, clipped to the grid."""
    lox, loy, size, gw, gh = grid
    cx = _cell(rx, lox, size, gw)
    cy = _cell(ry, loy, size, gh)
    best = math.inf
    k = -1
    ring = 0
    while True:
        if ring == 0:
            best, k = _cell_nearest(rx, ry, nodes, head[cy * gw + cx], nxt, best, k)
        else:
            x0, x1 = max(cx - ring, 0), min(cx + ring, gw - 1)
            for y in (cy - ring, cy + ring):
                if 0 <= y < gh:
                    for x in range(x0, x1 + 1):
                        best, k = _cell_nearest(rx, ry, nodes, head[y * gw + x], nxt, best, k)
            y0, y1 = max(cy - ring + 1, 0), min(cy + ring - 1, gh - 1)
            for x in (cx - ring, cx + ring):
                if 0 <= x < gw:
                    for y in range(y0, y1 + 1):
                        best, k = _cell_nearest(rx, ry, nodes, head[y * gw + x], nxt, best, k)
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


@numba.njit(**LEAF)
def _scan_nearest(rx: float, ry: float, scan: np.ndarray, bits: np.ndarray, n: int) -> int:
    """The first of the nodes ``0 .. n - 1`` nearest to (rx, ry), from the scan's copies of
    their x and y (``scan[0]``, ``scan[1]``), in three passes that the compiler vectorizes:
    the squared distances into ``scan[2]``, their minimum, the first index holding it.

    ``bits`` is ``scan[2]`` read as int64: squared distances are never negative or NaN, and
    non-negative doubles order as their bit patterns, so the integer minimum is the float one
    (the same node as the sequential pass with ``<``, ties to the smallest index)."""
    xs, ys, d2 = scan[0], scan[1], scan[2]
    for i in range(n):
        dx = xs[i] - rx
        dy = ys[i] - ry
        d2[i] = dx * dx + dy * dy
    m = bits[0]
    for i in range(1, n):
        v = bits[i]
        m = v if v < m else m
    k = n
    for i in range(n):
        j = i if bits[i] == m else n
        k = j if j < k else k
    return k


class _Tree(NamedTuple):
    """An RRT query's tree: node positions ``(cap, 2)``, each node's parent and, once the
    nearest-node grid is built, the next node in its cell (int64), the grid's first node
    per cell (int64, ``gw * gh``), and the scan's scratch ``(3, _GRID_FROM)`` (the first
    nodes' x and y, their squared distances: :func:`_scan_nearest`)."""

    nodes: np.ndarray
    parent: np.ndarray
    nxt: np.ndarray
    head: np.ndarray
    scan: np.ndarray


# Where _grow stopped, an int64 array: _IT iterations made, _N nodes, _GK the node nearest the
# goal, _BLOCKED the node whose extension toward the goal was blocked (or -1), _INDEXED whether
# the nearest-node grid is built
_IT, _N, _GK, _BLOCKED, _INDEXED = 0, 1, 2, 3, 4
_OUT, _REACHED, _FULL = 0, 1, 2  # _grow's outcomes: budget spent, goal reached, arrays full


@numba.njit(**LEAF)
def _grow(
    gx: float,
    gy: float,
    budget: int,
    bounds: np.ndarray,
    rrt: RRTParams,
    ca: CityArrays,
    rng_state: np.ndarray,
    tree: _Tree,
    grid: _Grid,
    loop: np.ndarray,
) -> int:
    """The RRT's iterations (see :func:`rrt_query`) on ``tree`` and the loop state ``loop``
    (``_IT`` ... ``_INDEXED``), updated in place, until the budget is spent (``_OUT``), a new
    node is within the goal tolerance (``_REACHED``: the last node) or the arrays are full
    before an iteration (``_FULL``: the caller grows them and calls again, which then goes on
    exactly where this call stopped).  The squared distance of node ``_GK`` to the goal is
    computed again from its position, with the same arithmetic as when it was added.

    A leaf kernel: the tree's arrays are its caller's, so the loop makes no reference counts
    (a loop that rebinds an array, as growing it does, counts references on every pass)."""
    step, goal_bias, tolerance = rrt
    nodes, parent, nxt, head, scan = tree
    bits = scan[2].view(np.int64)
    lox, loy, hix, hiy = bounds[0], bounds[1], bounds[2], bounds[3]
    _, _, size, gw, gh = grid
    cap = nodes.shape[0]
    it, n, gk, blocked_k = loop[_IT], loop[_N], loop[_GK], loop[_BLOCKED]
    indexed = loop[_INDEXED] != 0
    gdx, gdy = nodes[gk, 0] - gx, nodes[gk, 1] - gy
    gbest = gdx * gdx + gdy * gdy
    outcome = _OUT
    while it < budget:
        if n == cap:
            outcome = _FULL
            break
        to_goal = uniform01(rng_state) < goal_bias
        if to_goal:
            rx, ry = gx, gy
        else:
            rx = (hix - lox) * uniform01(rng_state) + lox
            ry = (hiy - loy) * uniform01(rng_state) + loy
        if to_goal:
            k = gk
        elif n >= _SCAN_WIDE and n < _GRID_FROM:
            k = _scan_nearest(rx, ry, scan, bits, n)
        elif n < _GRID_FROM:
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
            if not indexed:  # the tree got big: index it
                indexed = True
                for c in range(gw * gh):
                    head[c] = -1
                for i in range(n):
                    c = _cell(nodes[i, 1], loy, size, gh) * gw + _cell(nodes[i, 0], lox, size, gw)
                    nxt[i] = head[c]
                    head[c] = i
            k = _grid_nearest(rx, ry, nodes, head, nxt, grid)
        nx, ny = nodes[k, 0], nodes[k, 1]
        d = math.sqrt((nx - rx) * (nx - rx) + (ny - ry) * (ny - ry))
        if d > step:
            t = step / d
            x = nx + (rx - nx) * t
            y = ny + (ry - ny) * t
        else:
            x, y = rx, ry
        it += 1
        if to_goal and k == blocked_k:
            continue
        if not segment_free(nx, ny, x, y, ca):
            if to_goal:
                blocked_k = k
            continue
        nodes[n, 0], nodes[n, 1] = x, y
        if n < _GRID_FROM:
            scan[0, n], scan[1, n] = x, y
        parent[n] = k
        if indexed:
            c = _cell(y, loy, size, gh) * gw + _cell(x, lox, size, gw)
            nxt[n] = head[c]
            head[c] = n
        gdx, gdy = x - gx, y - gy
        d2_goal = gdx * gdx + gdy * gdy
        if d2_goal < gbest:
            gbest = d2_goal
            gk = n
        n += 1
        if math.sqrt(d2_goal) <= tolerance:
            outcome = _REACHED
            break
    loop[_IT], loop[_N], loop[_GK], loop[_BLOCKED] = it, n, gk, blocked_k
    loop[_INDEXED] = 1 if indexed else 0
    return outcome


@numba.njit(cache=True)
def rrt_query(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    budget: int,
    bounds: np.ndarray,
    rrt: RRTParams,
    ca: CityArrays,
    state: np.ndarray,
) -> tuple[np.ndarray, int]:
    """One RRT query as OMPL's ``RRT::solve`` (this module's docstring), at most ``budget``
    motion checks.  Returns (path from the start to the node within ``rrt.tolerance`` of the
    goal, motion checks made); the path is empty when the budget ran out.

    The nearest node is found by a scan of all nodes while the tree is small, then by a
    uniform grid of cells of side ``_CELL * range`` (the same node: exact, same tie rule).  The
    nearest node to the goal is kept as nodes are added (the same node and tie rule as a scan:
    only a strictly nearer node replaces it), and so is the node whose extension toward the goal
    was found blocked: a goal sample that picks it again makes the same motion check, so its
    answer is known (the iteration still counts).  The iterations run in :func:`_grow`; this
    kernel owns the tree's arrays and doubles them when they are full."""
    step = rrt[0]
    cap = 256
    nodes = np.empty((cap, 2))
    parent = np.empty(cap, dtype=np.int64)
    nxt = np.empty(cap, dtype=np.int64)
    nodes[0, 0], nodes[0, 1] = sx, sy
    parent[0] = -1
    scan = np.empty((3, _GRID_FROM))
    scan[0, 0], scan[1, 0] = sx, sy
    lox, loy, hix, hiy = bounds[0], bounds[1], bounds[2], bounds[3]
    size = step * _CELL
    gw = max(1, min(1024, int(math.ceil((hix - lox) / size))))
    gh = max(1, min(1024, int(math.ceil((hiy - loy) / size))))
    size = max((hix - lox) / gw, (hiy - loy) / gh)
    grid = _Grid(lox, loy, size, gw, gh)
    head = np.empty(gw * gh, dtype=np.int64)  # filled when the tree is indexed
    loop = np.zeros(5, dtype=np.int64)
    loop[_N], loop[_GK], loop[_BLOCKED] = 1, 0, -1
    while True:
        tree = _Tree(nodes, parent, nxt, head, scan)
        outcome = _grow(gx, gy, budget, bounds, rrt, ca, state, tree, grid, loop)
        if outcome != _FULL:
            break
        n = loop[_N]
        cap *= 2
        grown = np.empty((cap, 2))
        copy_rows(grown, 0, nodes, 0, n)
        nodes = grown
        grown_p = np.empty(cap, dtype=np.int64)
        grown_n = np.empty(cap, dtype=np.int64)
        for i in range(n):
            grown_p[i] = parent[i]
            grown_n[i] = nxt[i]
        parent, nxt = grown_p, grown_n
    it = loop[_IT]
    if outcome == _OUT:
        return np.empty((0, 2)), it
    length = 0
    j = loop[_N] - 1
    while j >= 0:
        length += 1
        j = parent[j]
    path = np.empty((length, 2))
    j = loop[_N] - 1
    for q in range(length - 1, -1, -1):
        path[q, 0], path[q, 1] = nodes[j, 0], nodes[j, 1]
        j = parent[j]
    return path, it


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
            copy_rows(out, 0, raw, 0, k + 1)
            out[k + 1, 0] = gx
            out[k + 1, 1] = gy
            return out
    return np.empty((0, 2))


# inline: typed into its caller, not a library of its own (planners/paths/batch.py)
@numba.njit(cache=True, inline="always")
def plan_path(
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    max_iterations: int,
    bounds: np.ndarray,
    rrt: RRTParams,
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
        raw, n_it = rrt_query(sx, sy, gx, gy, budget, bounds, rrt, ca, state)
        budget -= n_it
        used += n_it
        if raw.shape[0] == 0:
            break
        path = attach_goal(raw, gx, gy, ca)
        if path.shape[0] > 0:
            return path, used, True
    return np.empty((0, 2)), used, False
