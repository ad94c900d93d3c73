"""Benchmarks (JSON-ready dicts): env throughput (single and batched), mpe2's ``simple_tag``
(v4, or v3 before mpe2 1.2.0) for comparison, and planner decisions; the RRT sampler's are in
:mod:`planners.experiments.rrt_benchmark`.  ``scripts/benchmark.py`` runs them all;
``scripts/bench_env.py``, ``scripts/bench_mpe.py``, ``scripts/bench_vector.py`` and
``scripts/bench_rrt.py`` one each.  Speed is measured here, never asserted by tests.

The speed targets are one table, :data:`TARGETS`: :func:`check_targets` checks a benchmark's
JSON against it (the JSON's ``targets``), :func:`targets_markdown` renders it for the README
(a test checks that the README's table is this one) and the scripts quote it.

Env benchmarks draw random actions up front from a seeded Generator (a pool cycled through),
so the figure measures the env, not the sampler; a 200-step warm-up compiles the kernels, then
chunks of 2000 steps run until ``seconds`` have passed, resets counted in the time.  One step
moves all agents (simple_tag: 3 adversaries and 1 good agent; pursuit_v0: 2 agents).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planners.compile_helper import PRECOMPILE_ENV, helper_log
from planners.errors import ExperimentConfigError
from planners.experiments.bottlenecks import agent_run, held_by
from pursuit_env.config import DEFAULT_MAX_CYCLES
from pursuit_env.kernel_cache import COMPILE_LOG_ENV
from pursuit_env.threads import numba_threads

__all__ = [
    "TARGETS",
    "Target",
    "bench_cold_start",
    "check_target",
    "targets_markdown",
    "bench_smart",
    "check_targets",
    "machine",
    "bench_env",
    "bench_mpe",
    "bench_agents",
    "bench_gym_opponents",
    "bench_vector",
    "bench_vector_section",
    "vector_step_split",
    "measure_without_helper",
    "random_joint_actions",
]


def bench_env(seconds: float, seed: int, **env_kwargs: Any) -> dict[str, Any]:
    """Step ``pursuit_v0.parallel_env(**env_kwargs)`` with random actions for about
    ``seconds`` (after a short warm-up that compiles the kernels) and report the rate.

    Returns a dict with ``steps_per_s``, ``steps``, ``episodes``, ``detections``,
    ``seconds`` and the settings.
    """
    from pursuit_env import pursuit_v0
    from pursuit_env.config import AGENTS

    if not seconds > 0:
        raise ExperimentConfigError(f"seconds must be > 0, got {seconds}")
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
    """Step mpe2's ``simple_tag_v4`` (or, before mpe2 1.2.0, ``simple_tag_v3``)
    ``parallel_env(**env_kwargs)`` with random actions for about ``seconds`` and report the
    rate (same keys as ``bench_env``), or ``{"skipped": reason}`` when mpe2 is not
    installed."""
    if not seconds > 0:
        raise ExperimentConfigError(f"seconds must be > 0, got {seconds}")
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


README_FIRST_COMMAND = [
    "scripts/play.py", "--chaser", "smart", "--runner", "naive", "-K", "32", "-L", "8",
]  # fmt: skip


@dataclass(frozen=True)
class Target:
    """A speed target: ``benchmark`` (its block in the JSON), ``what`` is measured, the
    comparison ``op`` (``">="`` or ``"<="``) with ``value`` in ``unit``."""

    benchmark: str
    what: str
    op: str
    value: float
    unit: str

    def met(self, measured: float) -> bool:
        return measured >= self.value if self.op == ">=" else measured <= self.value

    def text(self) -> str:
        """The target as the README writes it (``≥ <value> <unit>``)."""
        v = self.value
        number = f"{int(v):,}" if float(v).is_integer() else f"{v:g}"
        unit = self.unit if self.unit == "×" else f" {self.unit}"
        return f"{'≥' if self.op == '>=' else '≤'} {number}{unit}"


TARGETS: dict[str, Target] = {
    # the env's own target, then the planning-speed issue's: "one core" = one process, one numba
    # thread; "two cores" = one process, two numba threads (the plans of a batch on two threads)
    "env_steps_per_s": Target(
        "env", "parallel env steps/s, random actions, no rendering", ">=", 10_000, "steps/s"
    ),
    "vector_env_steps_per_s_at_1024": Target(
        "vector",
        "batched env steps/s at N = 1024, random actions, all threads",
        ">=",
        1.5e6,
        "env steps/s",
    ),
    "vector_1024_over_single": Target(
        "vector", "batched env at N = 1024 over the single env (steps/s)", ">=", 40, "×"
    ),
    "rrt_compiled_plans_per_s": Target(
        "rrt", "compiled plans/s, one batched call, one core", ">=", 20_000, "plans/s"
    ),
    "rrt_compiled_over_ompl": Target(
        "rrt", "compiled over OMPL plans/s, one batched call each", ">=", 8, "×"
    ),
    "smartest_decision_1_core_s": Target(
        "agents", "smartest-chaser decision at (K, L) = (128, 16), one core", "<=", 0.16, "s"
    ),
    "smartest_decision_2_cores_s": Target(
        "agents", "smartest-chaser decision at (K, L) = (128, 16), two cores", "<=", 0.09, "s"
    ),
    "smartest_episode_2_cores_s": Target(
        "agents", "smartest-chaser 28-step episode at (128, 16), two cores", "<=", 3, "s"
    ),
    "smart_decision_ms": Target(
        "smart", "smart-chaser decision at (K, L) = (16, 4), one core", "<=", 2, "ms"
    ),
    "cold_start_s": Target(
        "cold_start", "the README's first command with an empty numba cache", "<=", 12, "s"
    ),
}
"""Every speed target, by the name the benchmark JSON's ``targets`` gives it."""


def check_target(
    name: str, measured: float | None, results: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The JSON row of target ``name``: the target, the measured value (None: not run) and
    whether it was met; for a target missed in the benchmark run ``results``, also the stage
    that holds it (``held_by``, :func:`planners.experiments.bottlenecks.held_by`; None where
    the run has no breakdown for it)."""
    t = TARGETS[name]
    row: dict[str, Any] = {
        "target": f"{t.op} {t.value:g}",
        "measured": measured,
        "met": None if measured is None else t.met(measured),
    }
    if row["met"] is False and results is not None:
        row["held_by"] = held_by(name, t.value, results)
    return row


def targets_markdown() -> str:
    """:data:`TARGETS` as the README's Markdown table."""
    lines = ["| target | benchmark | measured | goal |", "|---|---|---|---|"]
    for name, t in TARGETS.items():
        lines.append(f"| `{name}` | `{t.benchmark}` | {t.what} | {t.text()} |")
    return "\n".join(lines) + "\n"


def bench_agents(
    seed: int,
    workers: tuple[tuple[int, int], ...] = ((1, 1), (1, 2), (2, 1)),
    K: int = 128,
    L: int = 16,
    T: int = DEFAULT_MAX_CYCLES,
    episode: bool = True,
    path_bank: int | None = None,
    rrt_backend: str = "compiled",
) -> dict[str, Any]:
    """Time one smartest-chaser decision at t = 0 and one whole T-step chaser episode (a rollout
    with detection off, so that every episode has T decisions) at (K, L), for each
    ``(worker processes, numba threads per process)`` in ``workers``."""
    import numba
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
    for w, threads in workers:
        with numba_threads(threads):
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
            if w == 1:
                clock = _StageClock(agent)
                t0 = time.perf_counter()
                for rep in range(3):
                    agent.reset(seed=seed + 1 + rep)
                    agent.act(obs["chaser_0"], infos["chaser_0"])
                split: dict[str, float] | None = clock.split(time.perf_counter() - t0, 3)
            else:
                split = None  # the pool's workers plan: not timed here
            row: dict[str, Any] = {
                "workers": w,
                "threads": numba.get_num_threads(),
                "split_per_decision": split,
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


class _StageClock:
    """Times where a planner agent's decisions go (one worker): path sampling
    (``model.sampler.sample_many``), scoring (``model.visible_counts``), and the rest
    (inference, Python) as the difference to the decision's wall time."""

    def __init__(self, agent: Any) -> None:
        self.plans_s = 0.0
        self.scoring_s = 0.0
        self.plans = 0
        model = agent.model
        sampler, score = model.sampler, model.visible_counts

        clock = self

        class _TimedSampler:
            def __getattr__(self, name: str) -> Any:
                return getattr(sampler, name)

            def sample_many(self, starts: Any, goals: Any, n_steps: Any, rng: Any) -> Any:
                t0 = time.perf_counter()
                out = sampler.sample_many(starts, goals, n_steps, rng)
                clock.plans_s += time.perf_counter() - t0
                clock.plans += len(out)
                return out

        def timed_score(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            out = score(*args, **kwargs)
            clock.scoring_s += time.perf_counter() - t0
            return out

        model.sampler = _TimedSampler()
        model.visible_counts = timed_score

    def split(self, total_s: float, decisions: int) -> dict[str, float]:
        """Per decision: plans, scoring and overhead (seconds) and plans made."""
        return {
            "plans_s": self.plans_s / decisions,
            "scoring_s": self.scoring_s / decisions,
            "overhead_s": (total_s - self.plans_s - self.scoring_s) / decisions,
            "plans_per_decision": self.plans / decisions,
        }


def bench_smart(seed: int, K: int = 16, L: int = 4, decisions: int = 50) -> dict[str, Any]:
    """Smart-chaser decisions at (K, L) on one core (one worker, one numba thread):
    ``decisions`` first decisions (t = 0) of fresh episodes, after a warm-up; median and p95
    milliseconds."""
    import numpy as np

    from planners import make_agent
    from pursuit_env import pursuit_v0

    opts = {"chaser_start": "I", "runner_start": "E", "runner_goal": "I"}
    with numba_threads(1):
        agent = make_agent("chaser", "smart", K=K, L=L, max_cycles=DEFAULT_MAX_CYCLES, workers=1)
        env = pursuit_v0.parallel_env(max_cycles=DEFAULT_MAX_CYCLES)
        obs, infos = env.reset(seed=seed, options=opts)
        agent.reset(seed=seed)
        agent.act(obs["chaser_0"], infos["chaser_0"])  # warm-up
        times = []
        for rep in range(decisions):
            agent.reset(seed=seed + 1 + rep)
            t0 = time.perf_counter()
            agent.act(obs["chaser_0"], infos["chaser_0"])
            times.append(time.perf_counter() - t0)
        clock = _StageClock(agent)  # then the same decisions again, split into their stages
        t_all = 0.0
        for rep in range(decisions):
            agent.reset(seed=seed + 1 + rep)
            t0 = time.perf_counter()
            agent.act(obs["chaser_0"], infos["chaser_0"])
            t_all += time.perf_counter() - t0
        agent.close()
    ms = np.array(times) * 1e3
    return {
        "K": K,
        "L": L,
        "decisions": decisions,
        "split_per_decision": clock.split(t_all, decisions),
        "decision_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "mean_ms": float(ms.mean()),
    }


def _wait_for_helper(numba_dir: Path, t0: float, timeout_s: float = 600.0) -> float | None:
    """Seconds from ``t0`` until no helper process (:mod:`planners.precompile`) holds a lock
    under ``numba_dir``; None if none was started there."""
    if not any(numba_dir.glob("*/precompile*")):
        return None
    while any(numba_dir.glob("*/precompile-*.lock")) and time.perf_counter() - t0 < timeout_s:
        time.sleep(0.1)
    return time.perf_counter() - t0


def bench_cold_start() -> dict[str, Any]:
    """Wall time of the README's first command (after the install) with an empty numba cache,
    once more with the cache it left (warm), and on another empty cache without the helper
    process (``cold_no_helper``, ``PURSUIT_PRECOMPILE=0``), side by side; stderr's compile
    notice is recorded.  The cold run's helper (:mod:`planners.precompile`, on a second core)
    is waited for before the warm run: ``cold_helper_s`` is when it finished, from the cold
    run's start.  The compile times and kernels are the command's own process's, and the
    helper's (``cold_helper_compile_s``, ``cold_helper_kernels_compiled``)."""
    import subprocess
    import tempfile

    root = Path.cwd()  # the repository root: the README's command runs from there
    out: dict[str, Any] = {"command": " ".join(["python", *README_FIRST_COMMAND, "--gif ..."])}
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, *README_FIRST_COMMAND, "--gif", str(Path(tmp) / "demo.gif")]
        # as on a fresh machine: a helper process compiles beside the command's own
        runs = (("cold", "numba", "1"), ("warm", "numba", "1"), ("cold_no_helper", "bare", "0"))
        for label, cache, helper in runs:
            log = Path(tmp) / f"compile-{label}.json"
            env = {
                **os.environ,
                "NUMBA_CACHE_DIR": str(Path(tmp) / cache),
                PRECOMPILE_ENV: helper,
                COMPILE_LOG_ENV: str(log),
            }
            t0 = time.perf_counter()
            res = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
            out[f"{label}_s"] = time.perf_counter() - t0
            if label == "cold":  # its helper (planners.precompile) may still be compiling
                out["cold_helper_started"] = any(Path(tmp).glob("numba/*/precompile*"))
                out["cold_helper_s"] = _wait_for_helper(Path(tmp) / "numba", t0)
                helper_file = Path(helper_log(log))
                rows_h = json.loads(helper_file.read_text()) if helper_file.exists() else []
                out["cold_helper_compile_s"] = sum(r["exclusive_s"] for r in rows_h)
                out["cold_helper_kernels_compiled"] = len(rows_h)
            out[f"{label}_returncode"] = res.returncode
            out[f"{label}_compile_notice"] = "compiling planner kernels" in res.stderr
            rows = json.loads(log.read_text()) if log.exists() else []
            out[f"{label}_compile_s"] = sum(r["exclusive_s"] for r in rows)
            if label != "warm":
                out[f"{label}_kernels_compiled"] = len(rows)
            if label == "cold":
                total = out["cold_s"]
                out["cold_compile_share_by_kernel"] = [
                    {**r, "share_of_cold_start": r["exclusive_s"] / total}
                    for r in sorted(rows, key=lambda r: -r["exclusive_s"])[:20]
                ]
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
    """Each target of :data:`TARGETS` with its measured value in ``results`` (a benchmark
    run's JSON; None when not run) and whether it was met."""
    measured: dict[str, float | None] = dict.fromkeys(TARGETS)
    env = results.get("env") or results.get("vector", {}).get("single_env") or {}
    measured["env_steps_per_s"] = env.get("steps_per_s")
    vector = results.get("vector", {})
    measured["vector_env_steps_per_s_at_1024"] = vector.get("env_steps_per_s_at_1024")
    measured["vector_1024_over_single"] = vector.get("ratio_1024_over_single")
    rrt = results.get("rrt", {}).get("backends", {})
    if "compiled" in rrt:
        measured["rrt_compiled_plans_per_s"] = rrt["compiled"]["batch_plans_per_s"]
    if "compiled" in rrt and "ompl" in rrt:
        measured["rrt_compiled_over_ompl"] = results["rrt"]["compiled_over_ompl_batch"]
    one, two = agent_run(results, 1), agent_run(results, 2)
    if one is not None:
        measured["smartest_decision_1_core_s"] = one["decision_s"]
    if two is not None:
        measured["smartest_decision_2_cores_s"] = two["decision_s"]
        measured["smartest_episode_2_cores_s"] = two.get("episode_s")
    if "smart" in results:
        measured["smart_decision_ms"] = results["smart"]["decision_ms"]
    if "cold_start" in results:
        measured["cold_start_s"] = results["cold_start"]["cold_start_s"]
    return {name: check_target(name, value, results) for name, value in measured.items()}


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
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                env.reset(seed=seed)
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


def measure_without_helper() -> None:
    """Keep this process, and the worker processes it starts, from starting the compile helper
    (:func:`planners.compile_helper.start_helper`, ``PURSUIT_PRECOMPILE=0``): after a source
    change the kernel cache is cold, and a helper compiling on the other core would disturb the
    measurements.  The cold-start benchmark sets the variable itself for the commands it
    times."""
    os.environ[PRECOMPILE_ENV] = "0"


# -- the batched env ---------------------------------------------------------------------
def random_joint_actions(n: int, rng: np.random.Generator) -> list[dict[str, np.ndarray]]:
    """A pool of random joint actions for ``vector_env(n)``: ``max(4, 4096 // n)`` dicts of
    float32 ``(n, 3)`` arrays, uniform in [-1, 1] (about 4,096 worlds' worth), drawn from
    ``rng``."""
    from pursuit_env.config import AGENTS

    return [
        {a: rng.uniform(-1.0, 1.0, size=(n, 3)).astype(np.float32) for a in AGENTS}
        for _ in range(max(4, 4096 // n))
    ]


def _rate(
    step: Any, n: int, pool: list[Any], seconds: float, on_warm: Any = None
) -> dict[str, Any]:
    """``step`` called on the actions of ``pool`` in turn for about ``seconds``, after 20
    warm-up calls (then ``on_warm()``, when given, before the clock starts): the rates of ``n``
    env steps a call."""
    for i in range(20):  # warm-up: compile / load the kernels
        step(pool[i % len(pool)])
    if on_warm is not None:
        on_warm()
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
    role_sizes: tuple[int, ...] = (1, 64, 1024),
    thread_counts: tuple[int | None, ...] = (1, None),
    planner_sizes: tuple[int, ...] = (16,),
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Env steps/s of ``vector_env(N)`` (both agents, random actions) for each ``N`` in
    ``sizes``, of the single parallel env through the same harness (``single``), and of the
    chaser role against the batched scripted runner for each ``N`` in ``role_sizes`` and the
    runner role against the smart chaser (a planner per world, at its RL budget) for each ``N``
    in ``planner_sizes`` (about ``seconds`` each), once per numba thread count in
    ``thread_counts`` (None: all of ``NUMBA_NUM_THREADS``; each row's ``threads``).  Each run reports wall-clock
    (``env_steps_per_s``) and process CPU time (``env_steps_per_cpu_s``: CPU-seconds of all
    threads, less sensitive to a loaded machine)."""
    from pursuit_env import pursuit_v0
    from pursuit_env.config import AGENTS

    if not seconds > 0:
        raise ExperimentConfigError(f"seconds must be > 0, got {seconds}")
    all_sizes = [*sizes, *role_sizes, *planner_sizes]
    if any(isinstance(n, bool) or n < 1 for n in all_sizes):
        raise ExperimentConfigError(f"sizes must be >= 1, got {all_sizes}")
    bad = [t for t in thread_counts if t is not None and (isinstance(t, bool) or t < 1)]
    if bad or not thread_counts:
        raise ExperimentConfigError(
            f"thread counts must be integers >= 1 or None (all), got {list(thread_counts)}"
        )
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
    runs, role_runs, planner_runs = [], [], []

    def measure(env: Any, pool: list[Any], n: int, used: int, form: str, label: str) -> Any:
        row = _rate(env.step, n, pool, seconds)
        env.close()
        row["form"] = form
        row["threads"] = used
        rate = row["env_steps_per_s"]
        shown = f"{rate:,.1f}" if rate < 1000 else f"{rate:,.0f}"
        print(f"vector {label}N={n}, {used} thread(s): {shown} env steps/s", flush=True)
        return row

    def role_pool(n: int) -> list[np.ndarray]:
        return [rng.uniform(-1.0, 1.0, size=(n, 3)).astype(np.float32) for _ in range(4)]

    for threads in thread_counts:
        with numba_threads(threads) as used:
            for n in sizes:
                venv = pursuit_v0.vector_env(n, **env_kwargs)
                venv.reset(seed=seed)
                form = "multi-agent (dict of (N, 14) arrays), random actions"
                runs.append(measure(venv, random_joint_actions(n, rng), n, used, form, ""))
            for n in role_sizes:
                renv = pursuit_v0.vector_env(n, role="chaser", opponent="scripted", **env_kwargs)
                renv.reset(seed=seed)
                form = "Gymnasium VectorEnv, chaser vs batched scripted runner, random actions"
                row = measure(renv, role_pool(n), n, used, form, "chaser-vs-scripted ")
                role_runs.append(row)
            for n in planner_sizes:
                penv = pursuit_v0.vector_env(n, role="runner", opponent="smart", **env_kwargs)
                penv.reset(seed=seed)
                form = "Gymnasium VectorEnv, runner vs a smart chaser per world, random actions"
                row = measure(penv, role_pool(n), n, used, form, "runner-vs-smart ")
                planner_runs.append(row)
    return {
        "benchmark": "pursuit_v0.vector_env: N worlds per compiled step, no rendering",
        "single": single,
        "runs": runs,
        "role_runs": role_runs,
        "planner_runs": planner_runs,
        "seed": seed,
        "env_kwargs": {k: repr(v) for k, v in env_kwargs.items()},
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def vector_step_split(n: int, seconds: float, seed: int) -> dict[str, Any]:
    """Where a ``vector_env(n)`` step goes, on all of numba's threads (random actions, about
    ``seconds``): the compiled step of every world (the env's internal ``_Worlds.run``: the
    hand-off to the step workers and their step, timed by a wrapper on this instance) against
    the env's Python around it (action validation, reset draws, copies of the outputs, infos),
    in µs per step."""
    from pursuit_env import pursuit_v0
    from pursuit_env.threads import thread_count

    venv = pursuit_v0.vector_env(n)
    venv.reset(seed=seed)
    pool = random_joint_actions(n, np.random.default_rng(seed))
    worlds = venv._w  # the env's own state and step (private: timed, not changed)
    run = worlds.run
    spent = [0.0]

    def timed_run(*args: Any) -> None:
        t0 = time.perf_counter()
        run(*args)
        spent[0] += time.perf_counter() - t0

    def time_the_runs() -> None:  # from the end of the warm-up
        worlds.run = timed_run  # type: ignore[method-assign]

    row = _rate(venv.step, n, pool, seconds, on_warm=time_the_runs)
    venv.close()
    calls = row["env_steps"] // n
    step_us = row["seconds"] / calls * 1e6
    compiled_us = spent[0] / calls * 1e6
    return {
        "num_envs": n,
        "threads": thread_count(),
        "steps": calls,
        "step_us": step_us,
        "compiled_us": compiled_us,
        "python_us": step_us - compiled_us,
    }


def bench_vector_section(seconds: float, seed: int) -> dict[str, Any]:
    """The batched env at N = 1, 64, 1024, the single env (PettingZoo dict API; ``bench_env``
    and the batched benchmark's own harness, ``batched.single``, which the ratios use) and
    mpe2's simple_tag, measured one after the other in this run, with the ratios and whether
    the batched env's targets (:data:`TARGETS` ``vector_*``) were met."""
    single = bench_env(seconds=seconds, seed=seed)
    print(f"vector section, single env: {single['steps_per_s']:,.0f} steps/s", flush=True)
    mpe = bench_mpe(seconds=seconds, seed=seed)
    batched = bench_vector(seconds=seconds, seed=seed)
    most = max(r["threads"] for r in batched["runs"])
    runs = {r["num_envs"]: r for r in batched["runs"] if r["threads"] == most}
    ones = {r["num_envs"]: r for r in batched["runs"] if r["threads"] == 1}
    out: dict[str, Any] = {"single_env": single, "mpe": mpe, "batched": batched}
    if 1024 in runs:
        top, one = runs[1024], batched["single"]
        out["threads_at_1024"] = most
        out["env_steps_per_s_at_1024"] = top["env_steps_per_s"]
        out["env_steps_per_cpu_s_at_1024"] = top["env_steps_per_cpu_s"]
        if 1024 in ones:
            out["env_steps_per_s_at_1024_one_thread"] = ones[1024]["env_steps_per_s"]
        out["ratio_1024_over_single"] = top["env_steps_per_s"] / one["env_steps_per_s"]
        out["ratio_1024_over_single_cpu"] = top["env_steps_per_cpu_s"] / one["env_steps_per_cpu_s"]
        out["target_steps_met"] = TARGETS["vector_env_steps_per_s_at_1024"].met(
            top["env_steps_per_s"]
        )
        out["target_ratio_met"] = TARGETS["vector_1024_over_single"].met(
            out["ratio_1024_over_single"]
        )
        if mpe.get("steps_per_s"):
            out["ratio_1024_over_simple_tag"] = top["env_steps_per_s"] / mpe["steps_per_s"]
        with numba_threads(most):
            out["step_split"] = vector_step_split(1024, seconds, seed)
    print("vector:", {k: v for k, v in out.items() if not isinstance(v, dict)}, flush=True)
    return out
