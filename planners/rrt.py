"""Distributions over paths: RRT with exact motion checks, shortcutting, constant speed.

Every RRT run from A to B is one sample of the routes an agent might take (Fig. 1b of Seaman,
van de Meent & Wingate, arXiv 1812.01569).  :class:`PathSampler` turns such a run into exactly
what an agent walks in the env: one position per time step.

Pipeline of one sample
----------------------
1. **Plan** with the RRT of OMPL's ``geometric::RRT`` on the map's bounds: step ``range``
   0.05, goal bias 0.25, goal tolerance 0.01 (the paper's code).  Every tree edge is checked
   *exactly* by the compiled segment test of :mod:`pursuit_env.geometry` (a segment is blocked
   iff it has a point strictly inside a building; running along a wall or grazing a corner is
   allowed).  OMPL's default validator only samples states along a segment and lets paths
   clip corners.  Termination is by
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
   rejected and RRT plans again (counted in :attr:`PathSampler.rejected_paths`): an agent
   moving in fixed steps cannot take it.  When 11 plans in a row fail, the start lies in a slot
   that no move of length ``speed`` leads along; the walk then first steps out of it (the free
   move of length ``speed`` that ends nearest to the goal) and plans from there.  Only if that
   fails too does the walk follow the path and its vertices exactly, making some moves shorter
   (counted in :attr:`PathSampler.irregular_steps`).  Every move of a returned path is
   collision-free either way; ``tests/test_rrt.py`` requires no irregular step between
   landmarks and between random free points of Bremen.

Backends
--------
``PathSampler(city, config, backend="compiled")`` (the default) runs steps 1-4 for a whole batch
in one compiled call (:mod:`planners.paths.batch`), its plans spread over threads running
compiled blocks with the GIL released (as many as ``numba.get_num_threads()``, set by
``NUMBA_NUM_THREADS`` or :func:`share_threads`) whenever ``n_steps`` is given; the paths do not
depend on the thread count, since plan k draws only from its own random stream.  Its RRT is a numba implementation of OMPL's
``geometric::RRT::solve`` that follows it step by step (goal bias, uniform samples, exact
nearest node, extension by at most ``range``, one motion check per iteration, goal test on added
nodes, parent chain as the solution; see :mod:`planners.paths.rrt_kernel`).  ``backend="ompl"``
plans step 1 with OMPL's own ``geometric.RRT`` through its Python bindings, with a Python
``ob.MotionValidator`` calling the same exact segment test (:mod:`planners.ompl_backend`, the
only module importing ``ompl``; imported only when that backend is used).  Steps 2-4 are the
same compiled kernels for both.  The two use different random number generators, so their
paths differ sample by sample; ``tests/test_rrt_equivalence.py`` tests that they sample the
same distribution.

Seeding: every call of :meth:`PathSampler.sample` / :meth:`PathSampler.sample_many` /
:meth:`PathSampler.plan_raw` draws one seed from the caller's ``numpy.random.Generator``.  The
compiled backend seeds xoshiro256** streams with it (plan k of the call uses stream k) and draws
every random number of steps 1-2 from them; the OMPL backend seeds OMPL's process-global RNG,
builds a fresh ``RRT`` and runs the call's queries on it (``clear()`` between them), and draws
the shortcut uniforms from the Generator.  Either way, the same Generator state gives the same
paths, bit for bit, in any process.  A sampler pickles without compiled or OMPL objects and
rebuilds its backend lazily.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from planners.compile_helper import start_helper
from planners.compile_notice import announce_compile
from planners.errors import AgentConfigError, PlannerError
from planners.paths.batch import RowSeeds, pad_paths, raw_batch, sample_batch, sample_padded
from planners.streams import ChunkedGenerator
from pursuit_env.city import City, load_city
from pursuit_env.city_arrays import CityArrays, city_arrays
from pursuit_env.config import DEFAULT_SPEED
from pursuit_env.geometry import points_status

if TYPE_CHECKING:
    from planners.ompl_backend import OmplBackend

__all__ = [
    "RRTConfig",
    "PathSampler",
    "PlanningError",
    "RawPlans",
    "set_ompl_log_level",
    "share_threads",
]

Backend = Literal["compiled", "ompl"]
BACKENDS: tuple[str, ...] = ("compiled", "ompl")

PointLike = str | Sequence[float] | np.ndarray
PointsLike = str | Sequence[Any] | np.ndarray
RngLike = np.random.Generator | ChunkedGenerator | int | None


class PlanningError(PlannerError, RuntimeError):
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
    ``speed``                     env's      distance per env step (``config.DEFAULT_SPEED``): every move of a sampled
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
    results do not depend on machine load.  A goal that cannot be reached costs the whole budget
    before :class:`PlanningError`; points in slivers of free space (reachable only by moves within
    a few degrees of one direction) can exhaust it.  The paper's "trajectory optimizer" is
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
                raise AgentConfigError(f"RRTConfig.{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise AgentConfigError(f"RRTConfig.{name} must be finite, got {value!r}")
            return float(value)

        def integer(name: str, low: int) -> None:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise AgentConfigError(f"RRTConfig.{name} must be an int, got {value!r}")
            if value < low:
                raise AgentConfigError(f"RRTConfig.{name} must be >= {low}, got {value}")

        for name in ("range", "speed", "goal_tolerance"):
            if not number(name) > 0:
                raise AgentConfigError(f"RRTConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= number("goal_bias") <= 1.0:
            raise AgentConfigError(f"RRTConfig.goal_bias must be in [0, 1], got {self.goal_bias!r}")
        if not 0.0 < number("shortcut_range_ratio") <= 1.0:
            raise AgentConfigError(
                "RRTConfig.shortcut_range_ratio must be in (0, 1], "
                f"got {self.shortcut_range_ratio!r}"
            )
        if not 0.0 < number("smooth_fraction") <= 0.5:
            raise AgentConfigError(
                f"RRTConfig.smooth_fraction must be in (0, 0.5], got {self.smooth_fraction!r}"
            )
        integer("max_iterations", 1)
        integer("smooth_iterations", 0)
        if not isinstance(self.shortcut, bool):
            raise AgentConfigError(f"RRTConfig.shortcut must be a bool, got {self.shortcut!r}")


def share_threads(processes: int) -> int:
    """Give the compiled sampler's threads (``numba.get_num_threads()``) this process's share
    of the cores, ``cpu_count // processes`` (at least 1), so that ``processes`` worker
    processes do not oversubscribe them.  Results do not depend on it.  Returns the thread
    count set."""
    import numba

    most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    n = max(1, min(most, (os.cpu_count() or 1) // max(1, processes)))
    numba.set_num_threads(n)
    return n


def set_ompl_log_level(level: str = "none") -> None:
    """Set OMPL's log level (imports the OMPL backend): ``"none"`` (the default once an OMPL
    sampler is built), ``"error"``, ``"warn"``, ``"info"`` or ``"debug"``."""
    from planners.ompl_backend import set_ompl_log_level as set_level

    set_level(level)


@dataclass(frozen=True)
class RawPlans:
    """Step 1 alone (:meth:`PathSampler.plan_raw`): the raw RRT paths, each from its start to
    exactly its goal (float64 ``(n_i, 2)``, no shortcut, smoothing or walk), and the RRT
    iterations (motion checks) each took, summed over its queries when the goal had to be
    attached again (int64 ``(N,)``)."""

    paths: list[np.ndarray]
    iterations: np.ndarray

    def lengths(self) -> np.ndarray:
        """Euclidean length of each raw path."""
        return np.array([float(np.hypot(*np.diff(p, axis=0).T).sum()) for p in self.paths])


# -- endpoints: validation, broadcasting, the planning error -------------------------------------
def _points(city: City, value: PointsLike, name: str) -> np.ndarray:
    """Landmark name(s) or coordinates -> float64 (n, 2); validated finite."""
    if isinstance(value, str):
        arr = city.landmark(value)[None, :]
    elif (
        isinstance(value, (list, tuple))
        and len(value) > 0
        and all(isinstance(v, str) for v in value)
    ):
        arr = np.array([city.landmark(v) for v in value], dtype=np.float64)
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


def _check_free(
    city: City, bounds: np.ndarray, index: CityArrays, pts: np.ndarray, name: str
) -> None:
    """ValueError naming the first point of ``pts`` outside ``bounds`` or inside a building."""
    status = points_status(np.ascontiguousarray(pts), bounds, index)
    if status.any():
        k = int(np.flatnonzero(status)[0])
        where = f"outside the bounds {city.bounds}" if status[k] == 1 else "inside a building"
        raise ValueError(
            f"{name}[{k}] = ({pts[k, 0]}, {pts[k, 1]}) is {where} of city {city.name!r}"
        )


def _pairs(
    city: City,
    bounds: np.ndarray,
    index: CityArrays,
    starts: PointsLike,
    goals: PointsLike,
    rng: RngLike,
) -> tuple[np.ndarray, np.ndarray, np.random.Generator | ChunkedGenerator]:
    """Validated, broadcast (N, 2) start and goal arrays and the Generator (a
    :class:`~planners.streams.ChunkedGenerator` as it is)."""
    a = _points(city, starts, "start")
    b = _points(city, goals, "goal")
    if len(a) != len(b):
        if len(a) == 1:
            a = np.repeat(a, len(b), axis=0)
        elif len(b) == 1:
            b = np.repeat(b, len(a), axis=0)
        else:
            raise ValueError(f"starts and goals do not broadcast: {len(a)} starts, {len(b)} goals")
    _check_free(city, bounds, index, a, "start")
    _check_free(city, bounds, index, b, "goal")
    if isinstance(rng, (np.random.Generator, ChunkedGenerator)):
        gen = rng
    else:
        gen = np.random.default_rng(rng)
    return np.ascontiguousarray(a), np.ascontiguousarray(b), gen


def _draw_seed(gen: np.random.Generator) -> np.uint64:
    """A batch's seed: one uint64 draw from ``gen`` (plan k then uses stream k)."""
    return np.uint64(gen.integers(0, 2**64, dtype=np.uint64))


def _batch_seeds(gen: np.random.Generator | ChunkedGenerator, n: int) -> np.uint64 | RowSeeds:
    """The streams of ``n`` plans for :func:`sample_padded`: one seed from ``gen`` (plan k
    then uses stream k); for a chunked generator one seed per chunk from its own generator,
    and streams from 0 in each chunk."""
    if isinstance(gen, np.random.Generator):
        return _draw_seed(gen)
    seeds = np.empty(n, dtype=np.uint64)
    streams = np.empty(n, dtype=np.int64)
    for c in gen.chunks(n):
        seeds[c.start : c.stop] = _draw_seed(c.generator)
        streams[c.start : c.stop] = np.arange(c.stop - c.start)
    return RowSeeds(seeds, streams)


def _by_chunk(gen: ChunkedGenerator, n: int, sample: Any) -> Any:
    """``sample(generator, rows)`` for each chunk of ``n`` rows, joined in order (arrays
    concatenated, lists chained, :class:`RawPlans` joined field by field)."""
    parts = [sample(c.generator, slice(c.start, c.stop)) for c in gen.chunks(n)]
    if isinstance(parts[0], RawPlans):
        return RawPlans(
            [p for part in parts for p in part.paths],
            np.concatenate([part.iterations for part in parts]),
        )
    if isinstance(parts[0], list):
        return [p for part in parts for p in part]
    return np.concatenate(parts)


def _planning_error(
    city: City, config: RRTConfig, start: np.ndarray, goal: np.ndarray
) -> PlanningError:
    return PlanningError(
        f"RRT found no path from ({start[0]}, {start[1]}) to ({goal[0]}, {goal[1]}) in "
        f"city {city.name!r} within max_iterations={config.max_iterations} "
        "iterations"
    )


# -- the OMPL backend's lifecycle ----------------------------------------------------------------
class _LazyOmpl:
    """A sampler's OMPL backend (:class:`planners.ompl_backend.OmplBackend`): built, and
    ``ompl`` imported, on first use; dropped by :meth:`release`; never pickled."""

    def __init__(self, city: City, config: RRTConfig) -> None:
        self.city = city
        self.config = config
        self.backend: OmplBackend | None = None

    def get(self) -> OmplBackend:
        if self.backend is None:
            from planners.ompl_backend import OmplBackend

            bad_plan = functools.partial(_planning_error, self.city, self.config)
            self.backend = OmplBackend(self.city, self.config, bad_plan)
        return self.backend

    def release(self) -> None:
        if self.backend is not None:
            self.backend.release()
            self.backend = None

    def sample(
        self,
        counts: PathSampler,
        a: np.ndarray,
        b: np.ndarray,
        n_steps: int | None,
        gen: np.random.Generator,
    ) -> Any:
        """The OMPL backend's ``sample_batch``; adds the paths it rejected and its irregular
        steps to ``counts``'s tallies (also when it raises)."""
        backend = self.get()
        rejected, irregular = backend.rejected_paths, backend.irregular_steps
        try:
            return backend.sample_batch(a, b, n_steps, gen)
        finally:
            counts.rejected_paths += backend.rejected_paths - rejected
            counts.irregular_steps += backend.irregular_steps - irregular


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
    backend:
        ``"compiled"`` (default: the whole batch in one compiled call) or ``"ompl"`` (OMPL's
        RRT through its Python bindings, the reference); see the module docstring.

    Attributes
    ----------
    rejected_paths:
        RRT paths so far that could not be walked at constant speed and were planned again
        (module docstring, step 4).
    irregular_steps:
        Moves so far that are shorter than ``speed`` other than the last one into the goal
        (module docstring, step 4).
    """

    def __init__(
        self, city: City | str, config: RRTConfig | None = None, backend: Backend = "compiled"
    ) -> None:
        self.city = load_city(city)
        self.config = RRTConfig() if config is None else config
        if not isinstance(self.config, RRTConfig):
            raise TypeError(f"config must be an RRTConfig, got {type(self.config).__name__}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend: Backend = backend
        self.irregular_steps = 0
        self.rejected_paths = 0
        self._ompl = _LazyOmpl(self.city, self.config)
        self._init_scratch()

    def _init_scratch(self) -> None:
        if self.backend == "compiled":
            start_helper()  # on a cold kernel cache (planners.precompile)
        cfg, city = self.config, self.city
        self._bounds = np.array(city.bounds, dtype=np.float64)
        self._params = np.array(
            [
                cfg.range,
                cfg.goal_bias,
                cfg.goal_tolerance,
                cfg.speed,
                cfg.shortcut_range_ratio,
                cfg.smooth_fraction,
            ],
            dtype=np.float64,
        )
        self._iparams = np.array(
            [cfg.max_iterations, int(cfg.shortcut), cfg.smooth_iterations], dtype=np.int64
        )
        self._index = city_arrays(city)
        self._arrays = (self._bounds, self._index)

    # -- pickling: no backend objects ---------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        return {
            "city": self.city,
            "config": self.config,
            "backend": self.backend,
            "irregular_steps": self.irregular_steps,
            "rejected_paths": self.rejected_paths,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.city = state["city"]
        self.config = state["config"]
        self.backend = state["backend"]
        self.irregular_steps = state["irregular_steps"]
        self.rejected_paths = state["rejected_paths"]
        self._ompl = _LazyOmpl(self.city, self.config)
        self._init_scratch()

    def __repr__(self) -> str:
        return (
            f"PathSampler(city={self.city.name!r}, config={self.config}, backend={self.backend!r})"
        )

    def _compile_notice(self) -> Any:
        """The compiled backend announces its first compile (OMPL's closure always compiles)."""
        if self.backend == "compiled":
            return announce_compile()
        return contextlib.nullcontext()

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

        Raises ``ValueError`` for NaN, out-of-bounds or in-building endpoints (before any
        planning) and :class:`PlanningError` when RRT finds no path within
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
        """N paths in one call (one seed drawn from ``rng``; the compiled backend runs the
        whole batch in one compiled call).

        ``starts`` / ``goals``: ``(N, 2)`` arrays, ``(2,)`` points or landmark names (one or a
        list), broadcast against each other.  Returns a float64 array ``(N, n_steps, 2)``, or,
        with ``n_steps=None``, a list of N arrays ``(n_i, 2)`` each ending at its goal.  Path
        semantics as in :meth:`sample`.

        With a :class:`~planners.streams.ChunkedGenerator` as ``rng``, chunk ``c``'s rows are
        the paths ``sample_many`` gives for those rows with chunk ``c``'s generator, bit for bit
        (the compiled backend still plans all rows in one call); a :class:`PlanningError` then
        names the first row without a path.
        """
        if n_steps is not None:
            if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)):
                raise ValueError(f"n_steps must be an int or None, got {n_steps!r}")
            if n_steps < 1:
                raise ValueError(f"n_steps must be >= 1, got {n_steps}")
            n_steps = int(n_steps)
        with self._compile_notice():
            a, b, gen = _pairs(self.city, self._bounds, self._index, starts, goals, rng)
            n = len(a)
            if n == 0:
                return [] if n_steps is None else np.empty((0, n_steps, 2))
            if isinstance(gen, ChunkedGenerator) and (self.backend == "ompl" or n_steps is None):
                return _by_chunk(gen, n, lambda g, s: self.sample_many(a[s], b[s], n_steps, g))
            if self.backend == "ompl":
                assert isinstance(gen, np.random.Generator)
                return self._ompl.sample(self, a, b, n_steps, gen)
            if n_steps is not None:
                padded, rejected, irregular, failed = sample_padded(
                    a, b, _batch_seeds(gen, n), n_steps, self._params, self._iparams, *self._arrays
                )
                self.rejected_paths += rejected
                self.irregular_steps += irregular
                if failed >= 0:
                    raise _planning_error(self.city, self.config, a[failed], b[failed])
                return padded
            assert isinstance(gen, np.random.Generator)
            flat, offsets, rejected, irregular, failed = sample_batch(
                a, b, _draw_seed(gen), self._params, self._iparams, *self._arrays
            )
        self.rejected_paths += rejected
        self.irregular_steps += irregular
        if failed >= 0:
            raise _planning_error(self.city, self.config, a[failed], b[failed])
        if n_steps is not None:
            return pad_paths(flat, offsets, n_steps)
        return [flat[offsets[k] : offsets[k + 1]].copy() for k in range(n)]

    def plan_raw(self, starts: PointsLike, goals: PointsLike, rng: RngLike = None) -> RawPlans:
        """Step 1 alone: raw RRT paths (start to exactly the goal) and their iterations.

        Inputs, validation, broadcasting, seeding and errors as in :meth:`sample_many`.  For
        the compiled backend plan k uses the same random stream as path k of
        ``sample_many(starts, goals, rng=...)`` with the same Generator state, so
        ``plan_raw(...).paths[k]`` is the first raw RRT path behind that walk.
        """
        with self._compile_notice():
            a, b, gen = _pairs(self.city, self._bounds, self._index, starts, goals, rng)
            if len(a) == 0:
                return RawPlans([], np.zeros(0, dtype=np.int64))
            if isinstance(gen, ChunkedGenerator):
                return _by_chunk(gen, len(a), lambda g, s: self.plan_raw(a[s], b[s], g))
            if self.backend == "ompl":
                paths, iterations = self._ompl.get().plan_raw(a, b, gen)
                return RawPlans(paths, iterations)
            flat, offsets, iterations, failed = raw_batch(
                a, b, _draw_seed(gen), self._params, self._iparams, *self._arrays
            )
        if failed >= 0:
            raise _planning_error(self.city, self.config, a[failed], b[failed])
        paths = [flat[offsets[k] : offsets[k + 1]].copy() for k in range(len(a))]
        return RawPlans(paths, iterations)
