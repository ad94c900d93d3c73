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
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

BENCHES = ("env", "rrt", "agents", "mpe")


def bench_agents(
    seed: int,
    workers: tuple[int, ...] = (1, 2),
    K: int = 128,
    L: int = 16,
    T: int = 28,
    episode: bool = True,
    path_bank: int | None = None,
) -> dict[str, Any]:
    """Time one smartest-chaser decision at t = 0 and one whole T-step chaser episode (a rollout
    with detection off, so that every episode has T decisions) at (K, L)."""
    import numpy as np

    from planners import make_agent
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import rollout

    opts = {"chaser_start": "I", "runner_start": "E", "runner_goal": "I"}
    out: dict[str, Any] = {"K": K, "L": L, "T": T, "path_bank": path_bank, "runs": []}
    for w in workers:
        t0 = time.perf_counter()
        agent = make_agent(
            "chaser", "smartest", K=K, L=L, max_cycles=T, workers=w, runner_path_bank=path_bank
        )
        build_s = time.perf_counter() - t0
        env = pursuit_v0.parallel_env(max_cycles=T)
        obs, infos = env.reset(seed=seed, options=opts)
        agent.reset(seed=seed)
        agent.act(obs["chaser_0"], infos["chaser_0"])  # warm-up: worker start-up, JIT caches
        times = []
        for rep in range(3):
            agent.reset(seed=seed + 1 + rep)
            t0 = time.perf_counter()
            agent.act(obs["chaser_0"], infos["chaser_0"])
            times.append(time.perf_counter() - t0)
        row: dict[str, Any] = {
            "workers": w,
            "decision_s": float(np.median(times)),
            "decision_runs_s": times,
            "agent_build_s": build_s,
        }
        if episode:
            traj = rollout(
                lambda **kw: pursuit_v0.parallel_env(max_cycles=T, **kw),
                agent,
                "chaser",
                seed,
                opts,
            )
            row["episode_s"] = traj.runtime_s
            row["episode_steps"] = len(traj.positions) - 1
        agent.close()
        out["runs"].append(row)
        print(f"agents (bank={path_bank}): workers={w}: {row}", flush=True)
    return out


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
    p.add_argument(
        "--rrt-backend", choices=("compiled", "ompl"), default="compiled",
        help="RRT path sampler: compiled kernel (default) or OMPL's RRT (the reference)",
    )  # fmt: skip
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
        from bench_env import bench_env

        results["env"] = bench_env(seconds=args.env_seconds, seed=args.seed)
        print("env:", results["env"], flush=True)
    if "mpe" in todo:
        from bench_mpe import bench_mpe

        results["mpe"] = bench_mpe(seconds=args.env_seconds, seed=args.seed)
        ours = results.get("env", {}).get("steps_per_s")
        theirs = results["mpe"].get("steps_per_s")
        if ours and theirs:
            results["mpe"]["ratio_pursuit_over_simple_tag"] = ours / theirs
        print("mpe:", results["mpe"], flush=True)
    if "rrt" in todo:
        from bench_rrt import bench_rrt

        results["rrt"] = bench_rrt(n_plans=args.rrt_plans, seed=args.seed)
        print("rrt:", results["rrt"], flush=True)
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
    raise SystemExit(main())
