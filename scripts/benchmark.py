#!/usr/bin/env python
"""Benchmarks: env steps/s, RRT plans/s, planner decision and episode times.

Speed targets are checked here, never by timed unit tests:

=====================  ==================================================  ==============
what                   measured                                            target
=====================  ==================================================  ==============
env                    parallel env steps/s, random actions, no render     >= 10,000 /s
rrt                    plans/s incl. smoothing + resampling, Bremen        >= 2,000 /s
agents                 smartest-chaser decision at (K, L) = (128, 16) and  <= 1 s and
                       a whole 28-step episode, 1 and 2 workers            <= 30 s (2 w.)
gym                    ms per step of the Gym ids with each named          (reported)
                       opponent at its default (RL) budget
vector                 batched env (``vector_env``) env steps/s at N = 1,  >= 1,000,000 /s
                       64, 1024, random actions, one core; the single env  at N = 1024 and
                       and mpe2's simple_tag in the same run               >= 40x single
=====================  ==================================================  ==============

Usage::

    python scripts/benchmark.py --only env rrt --out results/benchmark.json
    python scripts/benchmark.py            # everything (takes a few minutes)

The JSON holds one object per benchmark with the machine's description.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

from planners.experiments.benchmarks import (
    bench_agents,
    bench_env,
    bench_gym_opponents,
    bench_mpe,
    bench_vector_section,
)
from planners.experiments.cli import add_debug_flag, run_cli

BENCHES = ("env", "rrt", "agents", "mpe", "gym", "vector")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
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
        type=int,
        nargs="+",
        default=[1, 2],
        help="worker counts for the agent benchmark",
    )
    p.add_argument("--no-episode", action="store_true", help="agents: time one decision only")
    p.add_argument(
        "--path-bank",
        type=int,
        nargs="+",
        default=[0],
        help="agents: runner path bank sizes to time (0 = off, every path fresh)",
    )
    add_debug_flag(p)
    args = p.parse_args(argv)
    todo = args.only or [b for b in BENCHES]
    results: dict[str, Any] = {
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
        },
        "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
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
        from bench_rrt import bench_rrt  # the sibling script (scripts/ is on sys.path)

        results["rrt"] = bench_rrt(n_plans=args.rrt_plans, seed=args.seed)
        print("rrt:", results["rrt"], flush=True)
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
            )
            for m in args.path_bank
        ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
