"""Throughput of the batched pursuit env (``pursuit_v0.vector_env``): env steps per second.

    python scripts/bench_vector.py --seconds 3 --seed 0 --sizes 1 64 1024   # prints JSON

:func:`bench_vector` is also imported by ``scripts/benchmark.py`` (``--only vector``), which
puts it side by side with the single env and mpe2's ``simple_tag`` in the same run.  It
measures as ``scripts/bench_env.py`` does: random actions drawn up front from a seeded
Generator (a pool cycled through), a warm-up that compiles the kernels, then batches of steps
until ``seconds`` have passed; autoresets are counted in the time.  One call of ``step`` moves
``N`` worlds, so env steps/s = ``N`` x calls/s.  The kernel is single-threaded: one core.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from typing import Any

import numpy as np

__all__ = ["bench_vector"]


def _rate(step: Any, n: int, pool: list[Any], seconds: float) -> dict[str, Any]:
    for i in range(20):  # warm-up: compile / load the kernels
        step(pool[i % len(pool)])
    calls = 0
    start, cpu_start = time.perf_counter(), time.process_time()
    elapsed = 0.0
    while elapsed < seconds:
        for _ in range(50):
            step(pool[calls % len(pool)])
            calls += 1
        elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    return {
        "num_envs": n,
        "env_steps_per_s": n * calls / elapsed,
        "env_steps_per_cpu_s": n * calls / cpu,
        "calls_per_s": calls / elapsed,
        "env_steps": n * calls,
        "seconds": elapsed,
        "cpu_seconds": cpu,
    }


def bench_vector(
    seconds: float,
    seed: int,
    sizes: tuple[int, ...] = (1, 64, 1024),
    role_sizes: tuple[int, ...] = (1024,),
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Env steps/s of ``vector_env(N)`` (both agents, random actions) for each ``N`` in
    ``sizes``, of the single parallel env through the same harness (``single``), and of the
    chaser role against the batched scripted runner for each ``N`` in ``role_sizes`` (about
    ``seconds`` each).  Each run reports wall-clock (``env_steps_per_s``) and process CPU time
    (``env_steps_per_cpu_s``: what one core does, less sensitive to a loaded machine)."""
    from pursuit_env import pursuit_v0
    from pursuit_env.core import AGENTS

    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    rng = np.random.default_rng(seed)
    # the single env through the same harness (PettingZoo dict API, reset on episode end)
    env = pursuit_v0.parallel_env(**env_kwargs)
    env.reset(seed=seed)

    def single_step(actions: dict[str, np.ndarray]) -> None:
        env.step(actions)
        if not env.agents:
            env.reset()

    pool1 = [
        {a: rng.uniform(-1.0, 1.0, size=3).astype(np.float32) for a in AGENTS} for _ in range(4096)
    ]
    single = _rate(single_step, 1, pool1, seconds)
    single["form"] = "pursuit_v0.parallel_env (dict API), random actions"
    print(f"single env: {single['env_steps_per_s']:,.0f} env steps/s", flush=True)
    runs = []
    for n in sizes:
        venv = pursuit_v0.vector_env(n, **env_kwargs)
        venv.reset(seed=seed)
        m = max(4, 4096 // n)  # pool of joint actions, ~4096 worlds' worth
        pool = [
            {a: rng.uniform(-1.0, 1.0, size=(n, 3)).astype(np.float32) for a in AGENTS}
            for _ in range(m)
        ]
        row = _rate(venv.step, n, pool, seconds)
        row["form"] = "multi-agent (dict of (N, 14) arrays), random actions"
        runs.append(row)
        print(f"vector N={n}: {row['env_steps_per_s']:,.0f} env steps/s", flush=True)
    role_runs = []
    for n in role_sizes:
        renv = pursuit_v0.vector_env(n, role="chaser", opponent="scripted", **env_kwargs)
        renv.reset(seed=seed)
        pool_r = [rng.uniform(-1.0, 1.0, size=(n, 3)).astype(np.float32) for _ in range(4)]
        row = _rate(renv.step, n, pool_r, seconds)
        row["form"] = "Gymnasium VectorEnv, chaser vs batched scripted runner, random actions"
        role_runs.append(row)
        print(f"vector chaser-vs-scripted N={n}: {row['env_steps_per_s']:,.0f} env steps/s")
    return {
        "benchmark": "pursuit_v0.vector_env: N worlds per compiled step, no rendering",
        "single": single,
        "runs": runs,
        "role_runs": role_runs,
        "seed": seed,
        "env_kwargs": {k: repr(v) for k, v in env_kwargs.items()},
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="per size (default 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024])
    args = parser.parse_args()
    print(json.dumps(bench_vector(args.seconds, args.seed, tuple(args.sizes)), indent=2))


if __name__ == "__main__":
    main()
