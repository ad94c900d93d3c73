"""Throughput of mpe2's ``simple_tag`` parallel env, for comparison with ``pursuit_v0``.

    python scripts/bench_mpe.py --seconds 5 --seed 0     # prints one JSON object

:func:`bench_mpe` measures exactly as ``scripts/bench_env.py``'s ``bench_env`` does: random
actions drawn up front from a seeded Generator (a pool cycled through), a 200-step warm-up,
then chunks of 2000 steps until ``seconds`` have passed, resets counted in the time (every
``max_cycles`` = 25 steps, simple_tag's default).  One step moves all agents (simple_tag: 3
adversaries and 1 good agent with the default arguments; pursuit_v0: 2 agents), so the two
figures are env steps per second of the parallel API.  ``scripts/benchmark.py`` prints the
ratio.  mpe2 1.2.0 renamed ``simple_tag_v3`` to ``simple_tag_v4``: whichever the installed
mpe2 has is used, and the JSON records which (``env``) and mpe2's version.  Needs the
``bench`` extra (``pip install mpe2``); without it ``bench_mpe`` returns ``{"skipped":
reason}``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from typing import Any

import numpy as np

__all__ = ["bench_mpe"]


def _action_pool(
    env: Any, agents: list[str], rng: np.random.Generator, n: int
) -> list[dict[str, Any]]:
    """``n`` joint random actions (ints for Discrete spaces, float32 arrays for Box)."""
    from gymnasium import spaces

    columns: dict[str, list[Any]] = {}
    for a in agents:
        space = env.action_space(a)
        if isinstance(space, spaces.Discrete):
            ints = rng.integers(space.start, space.start + space.n, size=n)
            columns[a] = [int(x) for x in ints]
        elif isinstance(space, spaces.Box):
            draws = rng.uniform(space.low, space.high, size=(n, *space.shape))
            columns[a] = list(draws.astype(space.dtype))
        else:
            raise TypeError(f"unsupported action space {space!r} of {a}")
    return [{a: columns[a][i] for a in agents} for i in range(n)]


def bench_mpe(seconds: float, seed: int, **env_kwargs: Any) -> dict[str, Any]:
    """Step mpe2's ``simple_tag_v4`` (or, before mpe2 1.2.0, ``simple_tag_v3``)
    ``parallel_env(**env_kwargs)`` with random actions for about ``seconds`` and report the
    rate (same keys as ``bench_env``), or ``{"skipped": reason}`` when mpe2 is not
    installed."""
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    import importlib

    try:
        mpe2 = importlib.import_module("mpe2")
    except ImportError as exc:
        return {"skipped": f"mpe2 is not installed ({exc}); pip install mpe2 (extra 'bench')"}
    module = name = None
    for name in ("simple_tag_v4", "simple_tag_v3"):
        try:
            module = importlib.import_module(f"mpe2.{name}")
            break
        except ImportError:
            continue
    if module is None:
        return {"skipped": f"mpe2 {getattr(mpe2, '__version__', '?')} has no simple_tag_v4/v3"}
    env = module.parallel_env(**env_kwargs)
    env.reset(seed=seed)
    agents = list(env.possible_agents)
    rng = np.random.default_rng(seed)
    pool = _action_pool(env, agents, rng, 4096)

    def run(n_steps: int, first_seed: int) -> tuple[int, int]:
        env.reset(seed=first_seed)
        episodes = 1
        for i in range(n_steps):
            env.step(pool[i % len(pool)])
            if not env.agents:  # every agent terminated or truncated
                env.reset()
                episodes += 1
        return n_steps, episodes

    run(200, seed)  # warm-up, as in bench_env
    steps = episodes = 0
    chunk = 2000
    start = time.perf_counter()
    elapsed = 0.0
    while elapsed < seconds:
        s, e = run(chunk, seed + 1 + episodes)
        steps, episodes = steps + s, episodes + e
        elapsed = time.perf_counter() - start
    env.close()
    return {
        "benchmark": f"mpe2 {name} parallel env, random actions, no rendering",
        "env": f"mpe2.{name}",
        "mpe2_version": _mpe2_version(mpe2),
        "steps_per_s": steps / elapsed,
        "steps": steps,
        "episodes": episodes,
        "agents": len(agents),
        "seconds": elapsed,
        "seed": seed,
        "env_kwargs": {k: repr(v) for k, v in env_kwargs.items()},
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def _mpe2_version(mpe2: Any) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mpe2")
    except PackageNotFoundError:
        return str(getattr(mpe2, "__version__", "unknown"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring time (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random actions")
    args = parser.parse_args()
    print(json.dumps(bench_mpe(args.seconds, args.seed), indent=2))


if __name__ == "__main__":
    main()
