#!/usr/bin/env python
"""Benchmarks: env steps/s, RRT plans/s (both backends side by side), planner decision and
episode times, the smart chaser at an RL opponent's budget, and the cold start.

Speed targets are checked here, never by timed unit tests (issue 10; a 2-core machine):

===========  ===========================================================  ======================
what         measured                                                     target
===========  ===========================================================  ======================
env          parallel env steps/s, random actions, no render              >= 10,000 /s
rrt          plans/s on one core, Bremen, random landmark pairs, incl.    >= 12,000 /s and
             shortcut, smoothing and walk: compiled and OMPL backends in  >= 8x OMPL
             the same run (one batched ``sample_many`` call; per-call
             ``sample()`` median / p95 ms beside it)
agents       smartest-chaser decision at (K, L) = (128, 16), fresh paths  <= 0.30 s (1 worker),
             (no path bank); a whole 28-step episode                      <= 0.16 s (2 workers),
                                                                          episode <= 5 s (2 w.)
smart        smart-chaser decision at (16, 4), one worker                 <= 3 ms
cold_start   the README's first command (``scripts/play.py ...``) with    <= 40 s
             an empty numba cache (``NUMBA_CACHE_DIR`` -> a fresh folder)
===========  ===========================================================  ======================

Usage::

    python scripts/benchmark.py --out results/benchmark.json              # everything (~5 min)
    python scripts/benchmark.py --only rrt smart --out /tmp/b.json
    python scripts/benchmark.py --only agents --agents-backends compiled ompl

The JSON holds one object per benchmark, the machine's description (CPU, cores, load average
before and after) and ``targets``: each target, the measured value and whether it was met.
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

BENCHES = ("env", "rrt", "agents", "smart", "cold_start", "mpe")
README_FIRST_COMMAND = [
    "scripts/play.py", "--chaser", "smart", "--runner", "naive", "-K", "32", "-L", "8",
]  # fmt: skip
TARGETS: dict[str, tuple[str, float]] = {
    # name: (comparison, value); the measured value comes from the benchmark's JSON
    "rrt_compiled_plans_per_s": (">=", 12_000.0),
    "rrt_compiled_over_ompl": (">=", 8.0),
    "smartest_decision_1_worker_s": ("<=", 0.30),
    "smartest_decision_2_workers_s": ("<=", 0.16),
    "smartest_episode_2_workers_s": ("<=", 5.0),
    "smart_decision_ms": ("<=", 3.0),
    "cold_start_s": ("<=", 40.0),
}


def bench_agents(
    seed: int,
    workers: tuple[int, ...] = (1, 2),
    K: int = 128,
    L: int = 16,
    T: int = 28,
    episode: bool = True,
    path_bank: int | None = None,
    rrt_backend: str = "compiled",
) -> dict[str, Any]:
    """Time one smartest-chaser decision at t = 0 and one whole T-step chaser episode (a rollout
    with detection off, so that every episode has T decisions) at (K, L)."""
    import numpy as np

    from planners import make_agent
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import rollout

    opts = {"chaser_start": "I", "runner_start": "E", "runner_goal": "I"}
    out: dict[str, Any] = {
        "K": K,
        "L": L,
        "T": T,
        "path_bank": path_bank,
        "rrt_backend": rrt_backend,
        "runs": [],
    }
    for w in workers:
        t0 = time.perf_counter()
        agent = make_agent(
            "chaser",
            "smartest",
            K=K,
            L=L,
            max_cycles=T,
            workers=w,
            runner_path_bank=path_bank,
            rrt_backend=rrt_backend,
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
        print(f"agents ({rrt_backend}, bank={path_bank}): workers={w}: {row}", flush=True)
    return out


def bench_smart(seed: int, K: int = 16, L: int = 4, decisions: int = 50) -> dict[str, Any]:
    """Smart-chaser decisions at (K, L), one worker: ``decisions`` first decisions (t = 0) of
    fresh episodes, after a warm-up; median and p95 milliseconds."""
    import numpy as np

    from planners import make_agent
    from pursuit_env import pursuit_v0

    opts = {"chaser_start": "I", "runner_start": "E", "runner_goal": "I"}
    agent = make_agent("chaser", "smart", K=K, L=L, max_cycles=28, workers=1)
    env = pursuit_v0.parallel_env(max_cycles=28)
    obs, infos = env.reset(seed=seed, options=opts)
    agent.reset(seed=seed)
    agent.act(obs["chaser_0"], infos["chaser_0"])  # warm-up
    times = []
    for rep in range(decisions):
        agent.reset(seed=seed + 1 + rep)
        t0 = time.perf_counter()
        agent.act(obs["chaser_0"], infos["chaser_0"])
        times.append(time.perf_counter() - t0)
    agent.close()
    ms = np.array(times) * 1e3
    return {
        "K": K,
        "L": L,
        "decisions": decisions,
        "decision_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "mean_ms": float(ms.mean()),
    }


def bench_cold_start() -> dict[str, Any]:
    """Wall time of the README's first command (after the install) with an empty numba cache,
    and once more with the cache it left (warm); stderr's compile notice is recorded."""
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parents[1]
    out: dict[str, Any] = {"command": " ".join(["python", *README_FIRST_COMMAND, "--gif ..."])}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba")}
        cmd = [sys.executable, *README_FIRST_COMMAND, "--gif", str(Path(tmp) / "demo.gif")]
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            res = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
            out[f"{label}_s"] = time.perf_counter() - t0
            out[f"{label}_returncode"] = res.returncode
            out[f"{label}_compile_notice"] = "compiling planner kernels" in res.stderr
    out["cold_start_s"] = out["cold_s"]
    print("cold_start:", out, flush=True)
    return out


def machine() -> dict[str, Any]:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import numpy as np

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "load_average_before": os.getloadavg(),
    }


def check_targets(results: dict[str, Any]) -> dict[str, Any]:
    """Each target with its measured value (None when not run) and whether it was met."""
    measured: dict[str, float | None] = dict.fromkeys(TARGETS)
    rrt = results.get("rrt", {}).get("backends", {})
    if "compiled" in rrt:
        measured["rrt_compiled_plans_per_s"] = rrt["compiled"]["batch_plans_per_s"]
    if "compiled" in rrt and "ompl" in rrt:
        measured["rrt_compiled_over_ompl"] = results["rrt"]["compiled_over_ompl_batch"]
    for block in results.get("agents", []):
        if block["rrt_backend"] != "compiled" or block["path_bank"] is not None:
            continue
        for run in block["runs"]:
            if run["workers"] == 1:
                measured["smartest_decision_1_worker_s"] = run["decision_s"]
            if run["workers"] == 2:
                measured["smartest_decision_2_workers_s"] = run["decision_s"]
                measured["smartest_episode_2_workers_s"] = run.get("episode_s")
    if "smart" in results:
        measured["smart_decision_ms"] = results["smart"]["decision_ms"]
    if "cold_start" in results:
        measured["cold_start_s"] = results["cold_start"]["cold_start_s"]
    out = {}
    for name, (op, target) in TARGETS.items():
        value = measured[name]
        met = None if value is None else (value >= target if op == ">=" else value <= target)
        out[name] = {"target": f"{op} {target:g}", "measured": value, "met": met}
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
        "--breakdown", action="store_true", help="rrt: also OMPL's cost per iteration (slower)"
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
    args = p.parse_args(argv)
    todo = args.only or [b for b in BENCHES]
    results: dict[str, Any] = {"machine": machine(), "date": time.strftime("%Y-%m-%dT%H:%M:%S")}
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

        results["rrt"] = bench_rrt(n_plans=args.rrt_plans, seed=args.seed, breakdown=args.breakdown)
        print("rrt:", {k: v for k, v in results["rrt"].items() if k != "backends"}, flush=True)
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
    raise SystemExit(main())
