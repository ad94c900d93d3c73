"""Benchmarks (JSON-ready dicts): env throughput, mpe2's ``simple_tag_v3`` for comparison and
planner decisions.  ``scripts/benchmark.py`` runs them all; ``scripts/bench_env.py`` and
``scripts/bench_mpe.py`` one each.  Speed is measured here, never asserted by tests.

Env benchmarks draw random actions up front from a seeded Generator (a pool cycled through),
so the figure measures the env, not the sampler; a 200-step warm-up compiles the kernels, then
chunks of 2000 steps run until ``seconds`` have passed, resets counted in the time.  One step
moves all agents (simple_tag: 3 adversaries and 1 good agent; pursuit_v0: 2 agents).
"""

from __future__ import annotations

import platform
import time
from typing import Any

import numpy as np

from pursuit_env.core import DEFAULT_MAX_CYCLES

__all__ = ["bench_env", "bench_mpe", "bench_agents", "bench_gym_opponents"]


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
    """Step ``mpe2.simple_tag_v3.parallel_env(**env_kwargs)`` with random actions for about
    ``seconds`` and report the rate (same keys as ``bench_env``), or ``{"skipped": reason}``
    when mpe2 is not installed."""
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    try:
        from mpe2 import simple_tag_v3
    except ImportError as exc:
        return {"skipped": f"mpe2 is not installed ({exc}); pip install mpe2 (extra 'bench')"}
    env = simple_tag_v3.parallel_env(**env_kwargs)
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
        "benchmark": "mpe2 simple_tag_v3 parallel env, random actions, no rendering",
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


def bench_agents(
    seed: int,
    workers: tuple[int, ...] = (1, 2),
    K: int = 128,
    L: int = 16,
    T: int = DEFAULT_MAX_CYCLES,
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


GYM_OPPONENTS = (
    ("pursuit_env/Chaser-v0", "naive"),
    ("pursuit_env/Chaser-v0", "smarter"),
    ("pursuit_env/Runner-v0", "naive"),
    ("pursuit_env/Runner-v0", "smart"),
    ("pursuit_env/Runner-v0", "smartest"),
    ("pursuit_env/Chaser-v0", "scripted"),
)


def bench_gym_opponents(
    steps: int = 200, seed: int = 0, pairs: tuple[tuple[str, str], ...] = GYM_OPPONENTS
) -> list[dict[str, Any]]:
    """Milliseconds per ``env.step`` of the Gym ids with each named opponent at its default
    budget (zero actions, 3 warm-up steps, episodes reset with consecutive seeds)."""
    import gymnasium as gym

    import pursuit_env  # noqa: F401  (registers the ids)

    rows = []
    for env_id, opponent in pairs:
        env = gym.make(env_id, opponent=opponent)
        env.reset(seed=seed)
        zero = np.zeros(3, dtype=np.float32)
        for _ in range(3):
            env.step(zero)
        episode = 0
        env.reset(seed=seed + 1)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                episode += 1
                env.reset(seed=seed + 1 + episode)
        elapsed = time.perf_counter() - t0
        env.close()
        rows.append(
            {
                "id": env_id,
                "opponent": opponent,
                "steps": steps,
                "ms_per_step": 1e3 * elapsed / steps,
            }
        )
    return rows
