"""The OMPL backend of :class:`planners.rrt.PathSampler`: OMPL's ``geometric.RRT`` through its
Python bindings, with an exact motion validator; the only library module that imports ``ompl``.

Step 1 of :mod:`planners.rrt` is OMPL's own planner: a Python ``ob.MotionValidator`` calls the
compiled segment test once per RRT iteration.  Steps 2-4 (shortcut, smoothing, walk) are the
kernels of :mod:`planners.paths` (``simplify``, ``walk``), shared with the compiled backend.

Seeding: OMPL's RNG is process-global and only planners created after ``RNG.setSeed`` use the
seed.  Each batch draws one OMPL seed from the caller's ``numpy.random.Generator``, seeds OMPL,
builds a fresh ``RRT`` and runs its queries (``clear()`` between them); the shortcut pass draws
its uniforms from the same Generator.  The same Generator state therefore gives the same paths,
bit for bit, in any process.  No OMPL object lives in a module global (nanobind reports leaks
at exit otherwise); a sampler pickles without its OMPL objects and rebuilds them lazily.
"""

from __future__ import annotations

import atexit
import weakref
from typing import Any

import numba
import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from planners.paths.rrt_kernel import attach_goal
from planners.paths.simplify import smooth_path
from planners.paths.walk import MAX_REPLANS, escape_move, walk_on_path, walk_path
from pursuit_env.city import City
from pursuit_env.city_arrays import city_arrays
from pursuit_env.geometry import any_blocked, point_free

__all__ = ["OmplBackend", "empty_square_queries", "set_ompl_log_level", "state_read_seconds"]

_OMPL_SEED_HIGH = 2**31 - 1  # OMPL seeds are uint32; 0 is reserved (OMPL warns on it)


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


class _IterationCapReached(Exception):
    """Raised inside the motion validator to stop RRT after max_iterations checks."""


_segment_checkers: dict[bytes, Any] = {}


def _segment_checker(city: City) -> Any:
    """``free(ax, ay, bx, by) -> bool``: the exact check with the city's arrays compiled in.

    Four float arguments instead of four more arrays halve numba's per-call dispatch cost in
    the motion validator, the hot path (one call per RRT iteration).  Compiled once per map
    and process (numba cannot cache closures on disk) and memoized by the map's edge data.
    Plain compiled functions, no OMPL objects.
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

    def __init__(self, city: City, config: Any) -> None:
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
        index = city_arrays(city)
        self.si.setStateValidityChecker(lambda s: point_free(s[0], s[1], box, index))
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


_live_backends: weakref.WeakSet[OmplBackend] = weakref.WeakSet()


@atexit.register
def _release_all() -> None:
    """Free OMPL objects before interpreter shutdown (nanobind reports leaks otherwise)."""
    for backend in list(_live_backends):
        backend.release()


class OmplBackend:
    """Steps 1-4 of :mod:`planners.rrt` with OMPL's RRT for one city and config.

    Not pickled itself: :class:`planners.rrt.PathSampler` rebuilds it lazily.  ``bad_plan``
    is called as ``bad_plan(start, goal)`` to build the :class:`planners.rrt.PlanningError` to
    raise.
    """

    def __init__(self, city: City, config: Any, bad_plan: Any) -> None:
        self.city = city
        self.config = config
        self.bad_plan = bad_plan
        self.bounds = np.array(city.bounds, dtype=np.float64)
        self.index = city_arrays(city)
        self.rejected_paths = 0
        self.irregular_steps = 0
        self._ctx: _OmplContext | None = None

    def context(self) -> _OmplContext:
        """The OMPL objects (built on first use); for measurements
        (:mod:`planners.experiments.rrt_benchmark`)."""
        if self._ctx is None:
            self._ctx = _OmplContext(self.city, self.config)
            _live_backends.add(self)
        return self._ctx

    def release(self) -> None:
        if self._ctx is not None:
            self._ctx.release()
            self._ctx = None

    def sample_batch(
        self, a: np.ndarray, b: np.ndarray, n_steps: int | None, gen: np.random.Generator
    ) -> Any:
        """Walks for the validated pairs ``a[k] -> b[k]`` (the sampler's ``sample_many``)."""
        n = len(a)
        out: Any = [] if n_steps is None else np.empty((n, n_steps, 2))
        ctx = self.context()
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

    def plan_raw(
        self, a: np.ndarray, b: np.ndarray, gen: np.random.Generator
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """Step 1 only: raw RRT paths ending exactly at the goal and motion checks per plan."""
        ctx = self.context()
        rrt = ctx.new_planner(int(gen.integers(1, _OMPL_SEED_HIGH)))
        paths = []
        iterations = np.zeros(len(a), dtype=np.int64)
        try:
            for k in range(len(a)):
                path, iterations[k] = self._plan(ctx, rrt, a[k], b[k])
                paths.append(path)
        finally:
            del rrt
        return paths, iterations

    def _one_path(
        self, ctx: _OmplContext, rrt: Any, start: np.ndarray, goal: np.ndarray, gen: Any
    ) -> np.ndarray:
        """Plan, shortcut, smooth and walk one path (module docstring of planners.rrt)."""
        walk, poly = self._walk_some_plan(ctx, rrt, start, goal, gen)
        if len(walk) > 0:
            return walk
        # every plan left the start where no move of length speed follows it (a narrow slot):
        # step out of the slot first, then plan from there
        ok, x, y = escape_move(
            start[0],
            start[1],
            goal[0],
            goal[1],
            self.config.speed,
            self.bounds,
            self.index,
        )
        if ok:
            first = np.array([x, y])
            rest, _ = self._walk_some_plan(ctx, rrt, first, goal, gen)
            if len(rest) > 0:
                return np.vstack([start[None, :], rest])
        walk, irregular = walk_on_path(poly, self.config.speed, self.index)
        self.irregular_steps += irregular
        return walk

    def _walk_some_plan(
        self, ctx: _OmplContext, rrt: Any, start: np.ndarray, goal: np.ndarray, gen: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``1 + MAX_REPLANS`` plans until one can be walked: (walk or empty, polyline)."""
        cfg = self.config
        for _ in range(MAX_REPLANS + 1):
            raw, _ = self._plan(ctx, rrt, start, goal)
            u = gen.random(4 * len(raw))
            poly = smooth_path(
                raw,
                u,
                cfg.shortcut,
                cfg.shortcut_range_ratio,
                cfg.smooth_iterations,
                cfg.smooth_fraction,
                self.index,
            )
            walk = walk_path(poly, cfg.speed, self.bounds, self.index)
            if len(walk) > 0:
                return walk, poly
            self.rejected_paths += 1
        return np.empty((0, 2)), poly

    def _plan(
        self, ctx: _OmplContext, rrt: Any, start: np.ndarray, goal: np.ndarray
    ) -> tuple[np.ndarray, int]:
        """Raw RRT path from start to exactly goal within the iteration budget, and the
        iterations it took."""
        if start[0] == goal[0] and start[1] == goal[1]:
            return np.array([start], dtype=np.float64), 0
        budget = self.config.max_iterations
        while budget > 0:
            raw = ctx.solve(rrt, start, goal, budget)
            budget -= ctx.iterations
            if len(raw) == 0:
                break
            raw[0] = start  # OMPL copies the start state; make it bit-exact
            path = attach_goal(raw, goal[0], goal[1], self.index)
            if len(path) > 0:
                return path, self.config.max_iterations - budget
        raise self.bad_plan(start, goal)


# -- measurements of OMPL itself (planners.experiments.rrt_benchmark) ----------------------------
class _CountingValidator(ob.MotionValidator):
    """A no-op Python motion validator that counts its calls (= RRT iterations)."""

    def __init__(self, si: Any) -> None:
        super().__init__(si)
        self.calls = 0

    def checkMotion(self, s1: Any, s2: Any) -> bool:  # noqa: N802 (OMPL's name)
        self.calls += 1
        return True


def empty_square_queries(
    starts: np.ndarray,
    goals: np.ndarray,
    seed: int,
    rrt_range: float,
    goal_bias: float,
    tol: float,
    python_callback: bool,
    trivial: bool = False,
) -> tuple[float, int]:
    """OMPL's RRT on the bare unit square (no map), one query per start/goal pair: the wall
    seconds of the queries and the calls of the Python motion validator (a no-op that counts,
    with ``python_callback``; else OMPL's own C++ checks and 0).  ``trivial`` puts each goal
    within the tolerance of its start (the fixed cost of a query).  For measurements only."""
    import time

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    validator = _CountingValidator(si) if python_callback else None
    if validator is not None:
        si.setMotionValidator(validator)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    ou.RNG.setSeed(seed)
    rrt = og.RRT(si)
    rrt.setRange(rrt_range)
    rrt.setGoalBias(goal_bias)
    rrt.setProblemDefinition(pdef)
    rrt.setup()
    a, b = space.allocState(), space.allocState()
    ptc = ob.plannerNonTerminatingCondition()
    t0 = time.perf_counter()
    for k in range(len(starts)):
        rrt.clear()
        pdef.clearSolutionPaths()
        pdef.clearStartStates()
        a[0], a[1] = float(starts[k, 0]), float(starts[k, 1])
        if trivial:  # goal within the tolerance of the start: the fixed cost of a query
            b[0], b[1] = float(starts[k, 0]) + 0.5 * tol, float(starts[k, 1])
        else:
            b[0], b[1] = float(goals[k, 0]), float(goals[k, 1])
        pdef.setStartAndGoalStates(a, b, tol)
        rrt.solve(ptc)
    elapsed = time.perf_counter() - t0
    calls = validator.calls if validator is not None else 0
    del rrt, pdef, a, b, ptc, validator, si, space  # OMPL objects before the interpreter ends
    return elapsed, calls


def state_read_seconds(reps: int = 100_000) -> float:
    """Seconds per read of two states' coordinates through the bindings (4 reads, what any
    Python motion check makes).  For measurements only."""
    import time

    space = ob.RealVectorStateSpace(2)
    s1, s2 = space.allocState(), space.allocState()
    t0 = time.perf_counter()
    for _ in range(reps):
        s1[0], s1[1], s2[0], s2[1]  # noqa: B018 (the reads are what is timed)
    seconds = (time.perf_counter() - t0) / reps
    del s1, s2, space
    return seconds
