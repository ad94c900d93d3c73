"""Throughput of the parallel pursuit env: steps per second with random actions, no rendering.

    python scripts/bench_env.py --seconds 5 --seed 0     # prints one JSON object

:func:`bench_env` is also imported by ``scripts/benchmark.py``.  Random actions are drawn up
front from a seeded Generator (a pool cycled through), so the figure measures the env, not the
sampler; resets are counted in the time (every ``max_cycles`` steps, or on detection).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from typing import Any

import numpy as np


def bench_env(seconds: float, seed: int, **env_kwargs: Any) -> dict[str, Any]:
    """Step ``pursuit_v0.parallel_env(**env_kwargs)`` with random actions for about
    ``seconds`` (after a short warm-up that compiles the kernels) and report the rate.

    Returns a dict with ``steps_per_s``, ``steps``, ``episodes``, ``detections``,
    ``seconds`` and the settings.
    """
    from pursuit_env import pursuit_v0
    from pursuit_env.core import AGENTS

    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    env = pursuit_v0.parallel_env(**env_kwargs)
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-1.0, 1.0, size=(4096, len(AGENTS), 3)).astype(np.float32)
    chaser, runner = AGENTS

    def run(n_steps: int, first_seed: int) -> tuple[int, int, int]:
        env.reset(seed=first_seed)
        episodes, detections = 1, 0
        for i in range(n_steps):
            a = pool[i % len(pool)]
            _, rew, term, trunc, _ = env.step({chaser: a[0], runner: a[1]})
            if term[chaser] or trunc[chaser]:
                detections += int(term[chaser])
                env.reset()
                episodes += 1
        return n_steps, episodes, detections

    run(200, seed)  # warm-up: compile / load the numba kernels
    steps = episodes = detections = 0
    chunk = 2000
    start = time.perf_counter()
    elapsed = 0.0
    while elapsed < seconds:
        s, e, d = run(chunk, seed + 1 + episodes)
        steps, episodes, detections = steps + s, episodes + e, detections + d
        elapsed = time.perf_counter() - start
    env.close()
    return {
        "benchmark": "pursuit_v0 parallel env, random actions, no rendering",
        "steps_per_s": steps / elapsed,
        "steps": steps,
        "episodes": episodes,
        "detections": detections,
        "seconds": elapsed,
        "seed": seed,
        "env_kwargs": {k: repr(v) for k, v in env_kwargs.items()},
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(json.dumps(bench_env(args.seconds, args.seed), indent=2))


if __name__ == "__main__":
    main()
