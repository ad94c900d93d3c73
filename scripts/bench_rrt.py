#!/usr/bin/env python
"""RRT path-sampler benchmark: plans per second on Bremen between random landmark pairs.

Every plan is the whole pipeline of :class:`planners.rrt.PathSampler`: OMPL RRT with exact
motion checks, shortcutting, smoothing and the constant-speed walk.  Reported:

* **per plan**: each pair planned by its own ``sample()`` call, timed one by one (median, p95
  and mean milliseconds; ``plans_per_s`` = 1000 / mean);
* **batched**: the same pairs in one ``sample_many(..., n_steps=28)`` call, the agents' hot
  path (``batch_plans_per_s``);
* **breakdown** (``breakdown``): the same pairs planned by OMPL's RRT alone (exact motion
  checks, no shortcutting, smoothing or walk), then once more with the same OMPL seed and a
  motion validator that only replays the answers recorded in the first pass (same tree, same
  iterations, no collision check).  The replay rate is the ceiling any motion check can reach
  through OMPL's Python callback (one per RRT iteration); ``iterations`` gives their number;
* **OMPL on an empty map** (``ompl_empty_map``): the same start/goal coordinates in the bare unit
  square, planned by OMPL's RRT with the same settings twice with the same OMPL seed: once with
  OMPL's own C++ validity checks (no Python at all) and once with a no-op Python motion
  validator (which counts the iterations).  This separates OMPL's own cost per iteration from
  the cost of one Python callback (the same two runs with each goal within the tolerance of
  its start give the fixed cost of a query).  ``floor_plans_per_s`` = 1 / (fixed cost +
  Bremen's mean iterations per plan x (C++ + callback cost per iteration)) bounds what OMPL's
  RRT with a Python motion check could reach on Bremen;
  ``floor_with_state_reads_plans_per_s`` adds the reads of the two states' coordinates that any
  such check makes.  (The only place outside ``planners/rrt.py`` that uses OMPL directly: a
  measurement, not a planner.)

The compile / warm-up cost (numba, first OMPL set-up) is paid before timing.  Usage::

    python scripts/bench_rrt.py --plans 3000 --seed 0
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from planners.experiments.cli import add_debug_flag, run_cli
from planners.rrt import PathSampler
from pursuit_env.city import load_city


def landmark_pairs(n: int, rng: np.random.Generator, n_landmarks: int) -> np.ndarray:
    """``n`` random ordered pairs of distinct landmark indices, shape (n, 2)."""
    i = rng.integers(0, n_landmarks, n)
    j = (i + rng.integers(1, n_landmarks, n)) % n_landmarks
    return np.column_stack([i, j])


def bench_rrt(n_plans: int = 3000, seed: int = 0, city: str = "bremen") -> dict[str, Any]:
    """Time ``n_plans`` plans between random landmark pairs; returns a JSON-able dict."""
    if n_plans < 1:
        raise ValueError(f"n_plans must be >= 1, got {n_plans}")
    town = load_city(city)
    sampler = PathSampler(town)
    rng = np.random.default_rng(seed)
    pairs = landmark_pairs(n_plans, rng, len(town.landmark_names))
    xy = town.landmark_xy
    sampler.sample_many(xy[:3], xy[3:6], None, rng)  # warm-up: numba, OMPL set-up

    times = np.empty(n_plans)
    for k, (i, j) in enumerate(pairs):
        t0 = time.perf_counter()
        sampler.sample(xy[i], xy[j], None, rng)
        times[k] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sampler.sample_many(xy[pairs[:, 0]], xy[pairs[:, 1]], 28, rng)
    batch_s = time.perf_counter() - t0
    breakdown = bench_breakdown(sampler, xy[pairs[:, 0]], xy[pairs[:, 1]], seed + 1)
    cfg = sampler.config
    empty = bench_ompl_empty_map(
        xy[pairs[:, 0]], xy[pairs[:, 1]], seed + 1, cfg.range, cfg.goal_bias, cfg.goal_tolerance
    )
    per_iteration = empty["cpp_only_us_per_iteration"] + empty["python_callback_us"]
    # an upper bound: trees on Bremen are larger than on the empty map (nearest-neighbour
    # queries cost more), and the real callback also reads the states and checks the motion
    fixed, iters = empty["query_fixed_cost_us"], breakdown["iterations_mean"]
    empty["floor_plans_per_s"] = 1e6 / (fixed + iters * per_iteration)
    empty["floor_with_state_reads_plans_per_s"] = 1e6 / (
        fixed + iters * (per_iteration + empty["state_reads_us"])
    )
    breakdown["ompl_empty_map"] = empty
    ms = times * 1e3
    return {
        "city": town.name,
        "plans": n_plans,
        "seed": seed,
        "plans_per_s": float(n_plans / times.sum()),
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "mean_ms": float(ms.mean()),
        "max_ms": float(ms.max()),
        "batch_plans_per_s": float(n_plans / batch_s),
        "breakdown": breakdown,
        "rejected_paths": sampler.rejected_paths,
        "irregular_steps": sampler.irregular_steps,
        "config": {k: getattr(sampler.config, k) for k in sampler.config.__dataclass_fields__},
    }


def bench_breakdown(
    sampler: PathSampler, starts: np.ndarray, goals: np.ndarray, seed: int
) -> dict[str, Any]:
    """Raw RRT with exact checks vs. a replay of its recorded answers (see the docstring).

    Uses the sampler's OMPL context directly (private API): this is a measurement of the
    planner's parts, not a way to plan.
    """
    ctx = sampler._context()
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
    """OMPL's RRT on the bare unit square: C++ only vs. with a no-op Python motion validator."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)

    class CountingValidator(ob.MotionValidator):  # type: ignore[misc]
        def __init__(self, si: Any) -> None:
            super().__init__(si)
            self.calls = 0

        def checkMotion(self, s1: Any, s2: Any) -> bool:  # noqa: N802 (OMPL's name)
            self.calls += 1
            return True

    def run(python_callback: bool, trivial: bool = False) -> tuple[float, int]:
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0.0)
        bounds.setHigh(1.0)
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        validator = CountingValidator(si) if python_callback else None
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

    n = len(starts)
    # reading both states' coordinates, which any motion check needs (4 binding calls)
    space = ob.RealVectorStateSpace(2)
    s1, s2 = space.allocState(), space.allocState()
    reps = 100_000
    t0 = time.perf_counter()
    for _ in range(reps):
        s1[0], s1[1], s2[0], s2[1]  # noqa: B018 (the reads are what is timed)
    state_reads = (time.perf_counter() - t0) / reps
    del s1, s2, space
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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--plans", type=int, default=3000, help="number of plans (default 3000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the pairs and of the planner")
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--out", type=Path, default=None, help="also write the result as JSON here")
    add_debug_flag(p)
    args = p.parse_args(argv)
    result = bench_rrt(args.plans, args.seed, args.city)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
