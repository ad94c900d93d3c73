"""Soak test: many env steps and planner decisions in one process, watching what leaks.

:func:`soak` runs ``env_steps`` steps of the PettingZoo env with random actions, then
``decisions`` decisions of a planner chaser (with a worker pool when ``workers > 1``) against a
naive runner, and reports the resident memory (RSS, of this process and of its worker
processes) after a warm-up and at the end of each phase, the open file descriptors and the
live child processes before and after.  Linux only (it reads ``/proc``).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import time
from typing import Any

import numpy as np

__all__ = ["rss_bytes", "open_fds", "soak"]


def rss_bytes(pid: int | None = None) -> int:
    """Resident set size of a process (this one by default), from ``/proc/PID/statm``."""
    with open(f"/proc/{pid or os.getpid()}/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE")


def open_fds() -> int:
    """Number of open file descriptors of this process."""
    return len(os.listdir("/proc/self/fd"))


def _children_rss() -> int:
    total = 0
    for child in mp.active_children():
        with contextlib.suppress(FileNotFoundError, ProcessLookupError):
            total += rss_bytes(child.pid)
    return total


def _growth(before: int, after: int) -> float:
    return (after - before) / before if before else 0.0


def soak(
    env_steps: int = 1_000_000,
    decisions: int = 2_000,
    workers: int = 2,
    level: str = "smart",
    K: int = 16,
    L: int = 4,
    warmup: float = 0.1,
    agent_options: dict[str, Any] | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Run the soak and return its figures (a JSON-ready dict); see the module docstring.

    ``warmup`` is the fraction of each phase after which the baseline RSS is read.
    """
    from planners import make_agent
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import episode_seeds

    if env_steps < 1 or decisions < 1:
        raise ValueError("env_steps and decisions must be >= 1")
    if not 0.0 < warmup < 1.0:
        raise ValueError(f"warmup must be in (0, 1), got {warmup!r}")
    rng = np.random.default_rng(seed)
    # the resource tracker is a per-process singleton holding one pipe: start it first so that
    # its descriptor is not counted as a leak
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    fds0 = open_fds()
    children0 = len(mp.active_children())
    out: dict[str, Any] = {"env_steps": env_steps, "decisions": decisions, "workers": workers}

    # -- phase 1: env steps with random actions ----------------------------------------------
    env = pursuit_v0.parallel_env()
    steps, episodes = 0, 0
    warm_at = max(1, int(warmup * env_steps))
    rss_warm = None
    t0 = time.perf_counter()
    while steps < env_steps:
        env.reset(seed=int(rng.integers(2**31)))
        episodes += 1
        while env.agents and steps < env_steps:
            a = rng.uniform(-1.0, 1.0, (2, 3)).astype(np.float32)
            env.step({"chaser_0": a[0], "runner_0": a[1]})
            steps += 1
            if steps == warm_at:
                rss_warm = rss_bytes()
    env.close()
    rss_end = rss_bytes()
    assert rss_warm is not None
    out["env"] = {
        "episodes": episodes,
        "seconds": time.perf_counter() - t0,
        "rss_after_warmup_mb": rss_warm / 2**20,
        "rss_end_mb": rss_end / 2**20,
        "rss_growth": _growth(rss_warm, rss_end),
    }

    # -- phase 2: planner decisions ----------------------------------------------------------
    opts = {"K": K, "L": L, "workers": workers, **dict(agent_options or {})}
    chaser = make_agent("chaser", level, **opts)
    runner = make_agent("runner", "naive")
    env = pursuit_v0.parallel_env()
    done, episodes = 0, 0
    warm_at = max(1, int(warmup * decisions))
    rss_warm = rss_warm_children = None
    t0 = time.perf_counter()
    while done < decisions:
        env_seed, c_seed, r_seed = episode_seeds(int(rng.integers(2**31)))
        obs, infos = env.reset(seed=env_seed)
        chaser.reset(seed=c_seed)
        runner.reset(seed=r_seed)
        episodes += 1
        while env.agents and done < decisions:
            actions = {
                "chaser_0": chaser.act(obs["chaser_0"], infos["chaser_0"]),
                "runner_0": runner.act(obs["runner_0"], infos["runner_0"]),
            }
            done += 1
            if done == warm_at:
                rss_warm, rss_warm_children = rss_bytes(), _children_rss()
            obs, _, _, _, infos = env.step(actions)
    rss_end, rss_end_children = rss_bytes(), _children_rss()
    seconds = time.perf_counter() - t0
    chaser.close()
    runner.close()
    env.close()
    assert rss_warm is not None and rss_warm_children is not None
    out["planner"] = {
        "level": level,
        "K": K,
        "L": L,
        "episodes": episodes,
        "seconds": seconds,
        "rss_after_warmup_mb": rss_warm / 2**20,
        "rss_end_mb": rss_end / 2**20,
        "rss_growth": _growth(rss_warm, rss_end),
        "workers_rss_after_warmup_mb": rss_warm_children / 2**20,
        "workers_rss_end_mb": rss_end_children / 2**20,
        "workers_rss_growth": _growth(rss_warm_children, rss_end_children),
    }
    deadline = time.monotonic() + 10.0
    while len(mp.active_children()) > children0 and time.monotonic() < deadline:
        time.sleep(0.05)
    out["open_fds_before"] = fds0
    out["open_fds_after"] = open_fds()
    out["child_processes_after"] = len(mp.active_children()) - children0
    return out
