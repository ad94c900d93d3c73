"""The RRT path-sampler benchmark (``scripts/bench_rrt.py``, ``scripts/benchmark.py --only
rrt``): plans per second on a city between random landmark pairs, both backends side by side
in one run; JSON-ready dicts.  Speed is measured here, never asserted by tests.

Every plan is the whole pipeline of :class:`planners.rrt.PathSampler`: RRT with exact motion
checks, shortcutting, smoothing and the constant-speed walk, for each backend (``compiled`` and
``ompl``) on the same pairs.  Reported per backend (``backends``) and as the ratio
``compiled_over_ompl`` of the per-plan rates:

* **per plan**: each pair planned by its own ``sample()`` call, timed one by one (median, p95
  and mean milliseconds; ``plans_per_s`` = 1000 / mean);
* **batched**: the same pairs in one ``sample_many(..., n_steps=28)`` call, the agents' hot
  path (``batch_plans_per_s``, one numba thread; ``batch_plans_per_s_all_threads``);
* **stages** (compiled backend): the plan split into the RRT, shortcut + smoothing and the
  walk, one thread, CPU time (:func:`bench_stages`);
* **profile** (added by ``scripts/benchmark.py``, compiled backend): a perf profile of the
  same plans grouped by stage (:func:`planners.experiments.profiling.plans_profile`);
* **breakdown** (``breakdown``, OMPL backend, with ``breakdown=True``): the same pairs planned
  by OMPL's RRT alone (exact motion checks, no shortcutting, smoothing or walk), then once more
  with the same OMPL seed and a motion validator that only replays the answers recorded in the
  first pass (same tree, same iterations, no collision check).  The replay rate is the ceiling
  any motion check can reach through OMPL's Python callback (one per RRT iteration);
  ``iterations`` gives their number;
* **OMPL on an empty map** (``ompl_empty_map``): the same start/goal coordinates in the bare
  unit square, planned by OMPL's RRT with the same settings twice with the same OMPL seed: once
  with OMPL's own C++ validity checks (no Python at all) and once with a no-op Python motion
  validator (which counts the iterations).  This separates OMPL's own cost per iteration from
  the cost of one Python callback (the same two runs with each goal within the tolerance of
  its start give the fixed cost of a query).  ``floor_plans_per_s`` = 1 / (fixed cost +
  the city's mean iterations per plan x (C++ + callback cost per iteration)) bounds what
  OMPL's RRT with a Python motion check could reach there;
  ``floor_with_state_reads_plans_per_s`` adds the reads of the two states' coordinates that any
  such check makes.  OMPL's objects come from :mod:`planners.ompl_backend` (the only module
  that imports OMPL): ``OmplBackend.context()`` and its measurement functions.

The compile / warm-up cost (numba, first OMPL set-up) is paid before timing.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numba
import numpy as np

from planners.errors import ExperimentConfigError
from planners.paths.batch import raw_batch, sample_padded, smooth_batch, walk_batch
from planners.rrt import BACKENDS, PathSampler
from pursuit_env.city import load_city
from pursuit_env.city_arrays import CityArrays, city_arrays, clearance_of, scan_only
from pursuit_env.clearance import BLOCKED, FREE, UNKNOWN, grid_verdicts
from pursuit_env.geometry import _blocked_kernel, points_status
from pursuit_env.threads import numba_threads

__all__ = [
    "bench_backend",
    "bench_breakdown",
    "bench_ompl_empty_map",
    "bench_rrt",
    "bench_stages",
    "landmark_pairs",
]


def landmark_pairs(n: int, rng: np.random.Generator, n_landmarks: int) -> np.ndarray:
    """``n`` random ordered pairs of distinct landmark indices, shape (n, 2)."""
    i = rng.integers(0, n_landmarks, n)
    j = (i + rng.integers(1, n_landmarks, n)) % n_landmarks
    return np.column_stack([i, j])


def bench_rrt(
    n_plans: int = 3000,
    seed: int = 0,
    city: str = "bremen",
    backends: tuple[str, ...] = BACKENDS,
    breakdown: bool = False,
) -> dict[str, Any]:
    """Time ``n_plans`` plans between random landmark pairs per backend; a JSON-able dict."""
    if n_plans < 1:
        raise ExperimentConfigError(f"n_plans must be >= 1, got {n_plans}")
    town = load_city(city)
    pairs = landmark_pairs(n_plans, np.random.default_rng(seed), len(town.landmark_names))
    xy = town.landmark_xy
    out: dict[str, Any] = {"city": town.name, "plans": n_plans, "seed": seed, "backends": {}}
    for name in backends:
        sampler = PathSampler(town, backend=name)  # type: ignore[arg-type]
        out["backends"][name] = bench_backend(sampler, xy[pairs[:, 0]], xy[pairs[:, 1]], seed)
        print(f"rrt {name}: {out['backends'][name]}", file=sys.stderr, flush=True)
    if "compiled" in out["backends"]:
        sampler = PathSampler(town, backend="compiled")
        out["stages"] = bench_stages(sampler, xy[pairs[:, 0]], xy[pairs[:, 1]], seed)
        print(f"rrt stages: {out['stages']}", file=sys.stderr, flush=True)
    if "compiled" in out["backends"] and "ompl" in out["backends"]:
        rows = out["backends"]
        out["compiled_over_ompl"] = rows["compiled"]["plans_per_s"] / rows["ompl"]["plans_per_s"]
        out["compiled_over_ompl_batch"] = (
            rows["compiled"]["batch_plans_per_s"] / rows["ompl"]["batch_plans_per_s"]
        )
    if breakdown:
        sampler = PathSampler(town, backend="ompl")
        starts, goals = xy[pairs[:, 0]], xy[pairs[:, 1]]
        parts = bench_breakdown(sampler, starts, goals, seed + 1)
        cfg = sampler.config
        empty = bench_ompl_empty_map(
            starts, goals, seed + 1, cfg.range, cfg.goal_bias, cfg.goal_tolerance
        )
        per_iteration = empty["cpp_only_us_per_iteration"] + empty["python_callback_us"]
        # an upper bound: trees on Bremen are larger than on the empty map (nearest-neighbour
        # queries cost more), and the real callback also reads the states and checks the motion
        fixed, iters = empty["query_fixed_cost_us"], parts["iterations_mean"]
        empty["floor_plans_per_s"] = 1e6 / (fixed + iters * per_iteration)
        empty["floor_with_state_reads_plans_per_s"] = 1e6 / (
            fixed + iters * (per_iteration + empty["state_reads_us"])
        )
        parts["ompl_empty_map"] = empty
        out["breakdown"] = parts
    return out


def bench_backend(
    sampler: PathSampler, starts: np.ndarray, goals: np.ndarray, seed: int
) -> dict[str, Any]:
    """Per-plan ``sample()`` calls timed one by one, then one batched ``sample_many`` call."""
    rng = np.random.default_rng(seed + 7)
    n = len(starts)
    sampler.sample_many(starts[:3], goals[:3], None, rng)  # warm-up: numba, OMPL set-up
    sampler.sample_many(starts[:3], goals[:3], 28, rng)  # and the threaded batch kernel
    times = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter()
        sampler.sample(starts[k], goals[k], None, rng)
        times[k] = time.perf_counter() - t0
    threads = numba.get_num_threads()
    with numba_threads(1):
        t0 = time.perf_counter()
        sampler.sample_many(starts, goals, 28, rng)
        batch_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    sampler.sample_many(starts, goals, 28, rng)
    batch_threads_s = time.perf_counter() - t0
    ms = times * 1e3
    return {
        "backend": sampler.backend,
        "plans": n,
        "plans_per_s": float(n / times.sum()),
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "mean_ms": float(ms.mean()),
        "max_ms": float(ms.max()),
        "batch_plans_per_s": float(n / batch_s),
        "threads": threads,
        "batch_plans_per_s_all_threads": float(n / batch_threads_s),
        "rejected_paths": sampler.rejected_paths,
        "irregular_steps": sampler.irregular_steps,
        "config": {k: getattr(sampler.config, k) for k in sampler.config.__dataclass_fields__},
    }


def _test_segments(city: Any, length: float, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` segments of ``length`` from uniform free points of ``city`` in random directions."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = city.bounds
    pts = np.column_stack([rng.uniform(x0, x1, 3 * n), rng.uniform(y0, y1, 3 * n)])
    free = points_status(pts, np.array(city.bounds, dtype=np.float64), city_arrays(city)) == 0
    a = np.ascontiguousarray(pts[free][:n])
    ang = rng.uniform(0.0, 2.0 * np.pi, len(a))
    b = np.ascontiguousarray(a + length * np.column_stack([np.cos(ang), np.sin(ang)]))
    return a, b


def _segment_ns(a: np.ndarray, b: np.ndarray, ca: CityArrays) -> float:
    """ns per exact segment test (``geometry.segments_blocked``'s kernel) on the segments
    ``a[i] -> b[i]``, one thread, with ``ca``'s clearance grid (or none: ``scan_only``)."""
    _blocked_kernel(a[:4], b[:4], ca)
    t0 = time.process_time()
    _blocked_kernel(a, b, ca)
    return (time.process_time() - t0) / len(a) * 1e9


def _grid_answers(a: np.ndarray, b: np.ndarray, ca: CityArrays) -> dict[str, float]:
    """Shares of the segments ``a[i] -> b[i]`` that ``ca``'s clearance grid answers free or
    blocked, and that it leaves to the scan (``pursuit_env.clearance.grid_verdict``)."""
    v = grid_verdicts(a, b, ca.clear, ca.frame)
    return {
        "free": float((v == FREE).mean()),
        "blocked": float((v == BLOCKED).mean()),
        "scanned": float((v == UNKNOWN).mean()),
    }


def _segment_tests(city: Any, n: int, seed: int) -> tuple[dict[str, float], dict[str, Any]]:
    """(ns per segment test, the grid's shares) for ``n`` RRT-sized (0.05) and ``n`` long (0.3)
    segments from uniform free points (:func:`_test_segments`, drawn once per length): with
    the clearance grid, by the scan alone, and what the grid answers."""
    ca = city_arrays(city)
    segments = {f"length_{x}": _test_segments(city, x, n, seed) for x in (0.05, 0.3)}
    ns = {key: _segment_ns(a, b, ca) for key, (a, b) in segments.items()}
    ns.update(
        {f"{key}_scan_only": _segment_ns(a, b, scan_only(ca)) for key, (a, b) in segments.items()}
    )
    answers = {key: _grid_answers(a, b, ca) for key, (a, b) in segments.items()}
    return ns, answers


def bench_stages(
    sampler: PathSampler, starts: np.ndarray, goals: np.ndarray, seed: int
) -> dict[str, Any]:
    """The compiled backend's plan split into its stages, one thread, CPU time: the RRT
    (:func:`~planners.paths.batch.raw_batch`), shortcut + smoothing
    (:func:`~planners.paths.batch.smooth_batch`) and the walk
    (:func:`~planners.paths.batch.walk_batch`), each over the same pairs, beside the whole
    pipeline (:func:`~planners.paths.batch.sample_padded`, which also re-plans the rare
    unwalkable paths); the RRT's motion checks per plan and how much of them the slowest 5% of
    plans make; ns per exact segment test for RRT-sized (0.05) and long (0.3) segments, and the
    shares of them the clearance grid answers."""
    p, ip, arrays = sampler._params, sampler._iparams, sampler._arrays
    seed64 = np.uint64(seed + 11)
    with numba_threads(1):
        raw_batch(starts[:3], goals[:3], seed64, p, ip, *arrays)  # warm-ups (compile)
        sample_padded(starts[:3], goals[:3], seed64, 28, p, ip, *arrays)
        fl, off, _, _ = raw_batch(starts[:3], goals[:3], seed64, p, ip, *arrays)
        sm, soff = smooth_batch(fl, off, seed64, p, ip, arrays[1])
        walk_batch(sm, soff, float(p[3]), *arrays)
        n = len(starts)
        t0 = time.process_time()
        flat, offsets, iterations, _ = raw_batch(starts, goals, seed64, p, ip, *arrays)
        t1 = time.process_time()
        smooth, smooth_off = smooth_batch(flat, offsets, seed64, p, ip, arrays[1])
        t2 = time.process_time()
        walked = walk_batch(smooth, smooth_off, float(p[3]), *arrays)
        t3 = time.process_time()
        sample_padded(starts, goals, seed64, 28, p, ip, *arrays)
        t4 = time.process_time()
    it = np.sort(iterations)
    tail = it[int(0.95 * n) :].sum() / it.sum()
    segment_ns, grid_answers = _segment_tests(sampler.city, 200_000, seed)
    return {
        "plans": n,
        "rrt_us": (t1 - t0) / n * 1e6,
        "simplify_us": (t2 - t1) / n * 1e6,
        "walk_us": (t3 - t2) / n * 1e6,
        "pipeline_us": (t4 - t3) / n * 1e6,
        "walkable": int(walked),
        "rrt_motion_checks_per_plan": {
            "mean": float(it.mean()),
            "median": float(np.median(it)),
            "p95": float(np.percentile(it, 95)),
            "max": int(it.max()),
            "share_in_slowest_5pct": float(tail),
        },
        "raw_vertices_per_plan": float(np.diff(offsets).mean()),
        "smoothed_vertices_per_plan": float(np.diff(smooth_off).mean()),
        "segment_test_ns": segment_ns,
        "grid_answers": grid_answers,
        "clearance_grid_bytes": int(sum(a.nbytes for a in clearance_of(sampler.city))),
    }


def bench_breakdown(
    sampler: PathSampler, starts: np.ndarray, goals: np.ndarray, seed: int
) -> dict[str, Any]:
    """Raw RRT with exact checks vs. a replay of its recorded answers (see the docstring).

    Uses the OMPL backend's objects (``OmplBackend.context()``): this is a measurement of the
    planner's parts, not a way to plan.
    """
    from planners.ompl_backend import OmplBackend

    adapter = OmplBackend(sampler.city, sampler.config, lambda a, b: RuntimeError("no path"))
    ctx = adapter.context()
    exact = ctx.validator.free
    answers: list[bool] = []

    def recording(ax: float, ay: float, bx: float, by: float) -> bool:
        ok = bool(exact(ax, ay, bx, by))
        answers.append(ok)
        return ok

    def run(free: Any) -> tuple[float, np.ndarray]:
        ctx.validator.free = free
        rrt = ctx.new_planner(seed)
        iters = np.empty(len(starts), dtype=np.int64)
        t0 = time.perf_counter()
        for k in range(len(starts)):
            ctx.solve(rrt, starts[k], goals[k], sampler.config.max_iterations)
            iters[k] = ctx.iterations
        elapsed = time.perf_counter() - t0
        del rrt
        return elapsed, iters

    try:
        run(exact)  # untimed: same work once, so both timed passes find warm caches
        answers.clear()
        _, iters = run(recording)
        replay = iter(answers)
        t_replay, iters_replay = run(lambda ax, ay, bx, by: next(replay))
        t_exact, _ = run(exact)
    finally:
        ctx.validator.free = exact
    if not np.array_equal(iters, iters_replay):
        raise RuntimeError("replay diverged from the recorded RRT run")
    n = len(starts)
    return {
        "raw_rrt_exact_plans_per_s": float(n / t_exact),
        "replay_plans_per_s": float(n / t_replay),
        "iterations_mean": float(iters.mean()),
        "iterations_median": float(np.median(iters)),
        "iterations_p95": float(np.percentile(iters, 95)),
        "us_per_iteration_exact": float(t_exact / iters.sum() * 1e6),
        "us_per_iteration_replay": float(t_replay / iters.sum() * 1e6),
    }


def bench_ompl_empty_map(
    starts: np.ndarray, goals: np.ndarray, seed: int, rrt_range: float, goal_bias: float, tol: float
) -> dict[str, Any]:
    """OMPL's RRT on the bare unit square: C++ only vs. with a no-op Python motion validator
    (:func:`planners.ompl_backend.empty_square_queries`)."""
    from planners.ompl_backend import empty_square_queries, state_read_seconds

    def run(python_callback: bool, trivial: bool = False) -> tuple[float, int]:
        return empty_square_queries(
            starts, goals, seed, rrt_range, goal_bias, tol, python_callback, trivial
        )

    n = len(starts)
    # reading both states' coordinates, which any motion check needs (4 binding calls)
    state_reads = state_read_seconds(100_000)
    t_fixed_cpp, _ = run(python_callback=False, trivial=True)
    t_fixed_py, fixed_calls = run(python_callback=True, trivial=True)
    t_cpp, _ = run(python_callback=False)
    t_py, calls = run(python_callback=True)
    # per query: fixed cost + iterations x cost per iteration (C++), + callbacks x callback cost
    fixed_iterations = fixed_calls / n
    callback = (t_py - t_cpp) / calls
    fixed = t_fixed_cpp / n
    per_iteration = (t_cpp / n - fixed) / (calls / n - fixed_iterations)
    return {
        "iterations_mean": calls / n,
        "query_fixed_cost_us": fixed * 1e6,
        "cpp_only_us_per_iteration": per_iteration * 1e6,
        "python_callback_us": callback * 1e6,
        "state_reads_us": state_reads * 1e6,
        "trivial_query_iterations_mean": fixed_iterations,
        "trivial_query_with_callback_us": t_fixed_py / n * 1e6,
    }
