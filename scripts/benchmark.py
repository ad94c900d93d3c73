#!/usr/bin/env python
"""Benchmarks: env steps/s (single and batched), RRT plans/s (both backends side by side),
planner decision and episode times, the smart chaser at an RL opponent's budget, the Gym ids'
opponents and the cold start.  The measurements are :mod:`planners.experiments.benchmarks`.

Speed targets are checked here, never by timed unit tests (a 2-core machine); they are one
table, ``planners.experiments.benchmarks.TARGETS`` (listed at the end of ``--help``, rendered in
the README):

===========  ================================================================================
what         measured
===========  ================================================================================
env          parallel env steps/s, random actions, no render
rrt          plans/s on one core (one numba thread), Bremen, random landmark pairs, incl.
             shortcut, smoothing and walk: compiled and OMPL backends in the same run (one
             batched ``sample_many`` call; per-call ``sample()`` median / p95 ms beside it; the
             batch on all threads too); :mod:`planners.experiments.rrt_benchmark`
agents       smartest-chaser decision at (K, L) = (128, 16), fresh paths (no path bank), one
             process with 1 and 2 numba threads and two worker processes; a whole 28-step
             episode
smart        smart-chaser decision at (16, 4), one core
cold_start   the README's first command (``scripts/play.py ...``) with an empty numba cache
             (``NUMBA_CACHE_DIR`` -> a fresh folder)
gym          ms per step of the Gym ids with each named opponent at its default (RL) budget
vector       batched env (``vector_env``) env steps/s at N = 1, 64, 1024, random actions, raw
             multi-agent form and chaser vs the batched scripted runner, on one numba thread
             and on all; the single env and mpe2's simple_tag in the same run
mpe          mpe2's simple_tag (v4, or v3) steps/s beside the env
===========  ================================================================================

Usage (from the repository root)::

    python scripts/benchmark.py --out results/benchmark.json              # everything
    python scripts/benchmark.py --only rrt smart --out /tmp/b.json
    python scripts/benchmark.py --only agents --agents-backends compiled ompl

The JSON holds one object per benchmark, the machine's description (CPU, cores, load average
before and after) and ``targets``: each target, the measured value and whether it was met.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

from planners.experiments.benchmarks import (
    TARGETS,
    bench_agents,
    bench_cold_start,
    bench_env,
    bench_gym_opponents,
    bench_mpe,
    bench_smart,
    bench_vector_section,
    check_targets,
    machine,
    measure_without_helper,
)
from planners.experiments.cli import add_debug_flag, run_cli

BENCHES = ("env", "rrt", "agents", "smart", "cold_start", "mpe", "gym", "vector")


def _workers_threads(text: str) -> tuple[int, int]:
    w, _, t = text.partition("x")
    try:
        out = (int(w), int(t or 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected W or WxT (ints), got {text!r}") from None
    if min(out) < 1:
        raise argparse.ArgumentTypeError(f"W and T must be >= 1, got {text!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    targets = "\n".join(
        f"  {name} ({t.benchmark}): {t.what}: {t.text()}" for name, t in TARGETS.items()
    )
    p = argparse.ArgumentParser(
        description=__doc__,
        epilog=f"speed targets (planners.experiments.benchmarks.TARGETS):\n{targets}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--only", nargs="+", choices=BENCHES, default=None, help="benchmarks to run (default: all)"
    )
    p.add_argument("--out", type=Path, default=Path("benchmark.json"), help="JSON file to write")
    p.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    p.add_argument("--env-seconds", type=float, default=3.0, help="duration of the env benchmark")
    p.add_argument(
        "--rrt-plans", type=int, default=3000, help="number of plans in the RRT benchmark"
    )
    p.add_argument(
        "--workers",
        type=_workers_threads,
        nargs="+",
        default=[(1, 1), (1, 2), (2, 1)],
        metavar="W[xT]",
        help="agents: worker processes, each with T numba threads (default: 1x1 1x2 2x1)",
    )
    p.add_argument("--no-episode", action="store_true", help="agents: time one decision only")
    p.add_argument(
        "--breakdown", action="store_true", help="rrt: also OMPL's cost per iteration (slower)"
    )
    p.add_argument(
        "--no-profile",
        action="store_true",
        help="rrt: skip the perf profile of a plan by stage (a child process compiles afresh)",
    )
    p.add_argument(
        "--agents-backends",
        nargs="+",
        choices=("compiled", "ompl"),
        default=["compiled"],
        help="agents: RRT backends to time (ompl for reference: slower)",
    )
    p.add_argument(
        "--path-bank",
        type=int,
        nargs="+",
        default=[0],
        help="agents: runner path bank sizes to time (0 = off, every path fresh)",
    )
    add_debug_flag(p)
    args = p.parse_args(argv)
    measure_without_helper()
    todo = args.only or [b for b in BENCHES]
    results: dict[str, Any] = {"machine": machine(), "date": time.strftime("%Y-%m-%dT%H:%M:%S")}
    if "env" in todo:
        results["env"] = bench_env(seconds=args.env_seconds, seed=args.seed)
        print("env:", results["env"], flush=True)
    if "mpe" in todo:
        results["mpe"] = bench_mpe(seconds=args.env_seconds, seed=args.seed)
        ours = results.get("env", {}).get("steps_per_s")
        theirs = results["mpe"].get("steps_per_s")
        if ours and theirs:
            results["mpe"]["ratio_pursuit_over_simple_tag"] = ours / theirs
        print("mpe:", results["mpe"], flush=True)
    if "vector" in todo:
        results["vector"] = bench_vector_section(args.env_seconds, args.seed)
    if "rrt" in todo:
        from planners.experiments.rrt_benchmark import bench_rrt

        results["rrt"] = bench_rrt(n_plans=args.rrt_plans, seed=args.seed, breakdown=args.breakdown)
        if not args.no_profile:  # where a plan's time goes, by stage (perf, in a child process)
            from planners.experiments.profiling import plans_profile

            results["rrt"]["profile"] = plans_profile(args.rrt_plans, 10, args.seed)
            print("rrt profile:", results["rrt"]["profile"], flush=True)
        print("rrt:", {k: v for k, v in results["rrt"].items() if k != "backends"}, flush=True)
    if "gym" in todo:
        results["gym"] = bench_gym_opponents(seed=args.seed)
        print("gym:", results["gym"], flush=True)
    if "agents" in todo:
        results["agents"] = [
            bench_agents(
                seed=args.seed,
                workers=tuple(args.workers),
                episode=not args.no_episode,
                path_bank=m or None,
                rrt_backend=backend,
            )
            for backend in args.agents_backends
            for m in args.path_bank
        ]
    if "smart" in todo:
        results["smart"] = bench_smart(seed=args.seed)
        print("smart:", results["smart"], flush=True)
    if "cold_start" in todo:
        results["cold_start"] = bench_cold_start()
    results["machine"]["load_average_after"] = os.getloadavg()
    results["targets"] = check_targets(results)
    for name, row in results["targets"].items():
        print(f"target {name}: {row}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
