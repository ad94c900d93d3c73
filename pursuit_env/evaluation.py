"""Evaluation loops: whole episodes between two policies, single-agent rollouts and scoring.

A *policy* is any object with ``reset(seed)`` and ``act(observation, info) -> action`` (the
planning agents, the scripted agents, a wrapped SB3 model).

Why rollouts.  Before detection the chaser never observes the runner, so the chaser's moves do
not depend on the runner; a runner that plans once from the chaser's start (the naive runner,
the smarter runner with ``replan_every=None``) does not depend on the chaser's later moves
either.  One chaser rollout can therefore be scored against many runner paths:
:func:`first_detection` replays the env's detection rule (with either gaze rule) on the two
trajectories and returns the step the env would have ended at.  The tests check this against
direct env episodes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pursuit_env.agent import Agent as Policy
from pursuit_env.city import City
from pursuit_env.config import CHASER, RUNNER
from pursuit_env.geometry import visible
from pursuit_env.step_kernels import oracle_gaze_step

__all__ = [
    "Policy",
    "StandStill",
    "Trajectory",
    "EpisodeResult",
    "episode_seeds",
    "run_episode",
    "rollout",
    "first_detection",
    "oracle_gaze",
]


class StandStill:
    """A policy that never moves (gaze unchanged): the other side of a rollout."""

    def reset(self, seed: Any = None) -> None:
        pass

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        cos, sin = float(observation[2]), float(observation[3])
        return np.array([0.0, 0.0, math.atan2(sin, cos) / math.pi], dtype=np.float32)


def episode_seeds(seed: int | np.random.SeedSequence) -> tuple[int, int, int]:
    """(env seed, chaser seed, runner seed) spawned from one episode seed."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return tuple(int(c.generate_state(1, np.uint32)[0]) for c in ss.spawn(3))  # type: ignore[return-value]


@dataclass
class Trajectory:
    """Positions ``(T+1, 2)`` and gaze angles ``(T+1,)`` of one agent, with per-step extras."""

    positions: np.ndarray
    gazes: np.ndarray
    steps: list[dict[str, Any]] = field(default_factory=list)
    runtime_s: float = 0.0


@dataclass
class EpisodeResult:
    detected: bool
    detection_step: int | None
    steps: int
    chaser: Trajectory
    runner: Trajectory
    rewards: dict[str, float]
    runtime_s: float


def run_episode(
    env: Any,
    chaser: Policy,
    runner: Policy,
    seed: int | tuple[int, int],
    options: dict[str, Any] | None = None,
    on_step: Callable[[Any, dict[str, Any], dict[str, Any]], bool | None] | None = None,
) -> EpisodeResult:
    """Play one episode of a parallel env; ``on_step(env, observations, infos)`` is called after
    reset and after every step (for rendering, overlays, logging); when it returns True the
    episode stops there (``steps`` counts the steps played).

    ``seed`` is the episode's seed (:func:`episode_seeds` spawns the env's, the chaser's and the
    runner's from it), or a pair ``(chaser seed, runner seed)`` of two :func:`rollout` seeds:
    then the env and the chaser are seeded as in the chaser's rollout and the runner as in the
    runner's, so each agent starts as it did there (the pairing of two rollouts, played)."""
    if isinstance(seed, tuple):
        env_seed, c_seed, _ = episode_seeds(seed[0])
        r_seed = episode_seeds(seed[1])[2]
    else:
        env_seed, c_seed, r_seed = episode_seeds(seed)
    t0 = time.perf_counter()
    obs, infos = env.reset(seed=env_seed, options=options)
    chaser.reset(seed=c_seed)
    runner.reset(seed=r_seed)
    track: dict[str, list[Any]] = {a: [infos[a]["position"]] for a in (CHASER, RUNNER)}
    gaze: dict[str, list[float]] = {a: [infos[a]["gaze"]] for a in (CHASER, RUNNER)}
    totals = {CHASER: 0.0, RUNNER: 0.0}
    detected_at: int | None = None
    stop = on_step is not None and on_step(env, obs, infos) is True
    steps = 0
    while env.agents and not stop:
        actions = {
            CHASER: chaser.act(obs[CHASER], infos[CHASER]),
            RUNNER: runner.act(obs[RUNNER], infos[RUNNER]),
        }
        obs, rewards, _, _, infos = env.step(actions)
        steps += 1
        for a in (CHASER, RUNNER):
            totals[a] += float(rewards[a])
            track[a].append(infos[a]["position"])
            gaze[a].append(infos[a]["gaze"])
        if infos[CHASER]["detected"] and detected_at is None:
            detected_at = steps
        if on_step is not None:
            stop = on_step(env, obs, infos) is True
    runtime = time.perf_counter() - t0
    trajs = {a: Trajectory(np.array(track[a]), np.array(gaze[a])) for a in (CHASER, RUNNER)}
    return EpisodeResult(
        detected=detected_at is not None,
        detection_step=detected_at,
        steps=steps,
        chaser=trajs[CHASER],
        runner=trajs[RUNNER],
        rewards=totals,
        runtime_s=runtime,
    )


def rollout(
    env_factory: Callable[..., Any],
    policy: Policy,
    role: str,
    seed: int,
    options: dict[str, Any] | None = None,
    record: Callable[[Policy], dict[str, Any]] | None = None,
) -> Trajectory:
    """One agent's whole episode with detection switched off and the other agent standing still.

    ``env_factory(detection=False)`` must build the parallel env.  ``record(policy)`` is called
    after every decision; what it returns is kept in ``Trajectory.steps`` (e.g. diagnostics).
    The policy receives the same seed as in :func:`run_episode`, so its trajectory equals the
    one it walks in a direct episode until detection.
    """
    agent = CHASER if role == "chaser" else RUNNER
    other = RUNNER if agent == CHASER else CHASER
    env = env_factory(detection=False)
    env_seed, c_seed, r_seed = episode_seeds(seed)
    t0 = time.perf_counter()
    obs, infos = env.reset(seed=env_seed, options=options)
    policy.reset(seed=c_seed if agent == CHASER else r_seed)
    still = StandStill()
    pos, gz, extras = [infos[agent]["position"]], [infos[agent]["gaze"]], []
    while env.agents:
        actions = {
            agent: policy.act(obs[agent], infos[agent]),
            other: still.act(obs[other], infos[other]),
        }
        if record is not None:
            extras.append(record(policy))
        obs, _, _, _, infos = env.step(actions)
        pos.append(infos[agent]["position"])
        gz.append(infos[agent]["gaze"])
    env.close()
    return Trajectory(np.array(pos), np.array(gz), extras, time.perf_counter() - t0)


def oracle_gaze(
    chaser_positions: np.ndarray,
    runner_positions: np.ndarray,
    initial_gaze: float,
    oracle_range: float = 0.4,
) -> np.ndarray:
    """The paper's original ground-truth gaze rule, per step (the env's rule,
    :func:`pursuit_env.step_kernels.oracle_gaze_step`): at the runner's true position when within
    ``oracle_range`` (and not at the chaser's point), else along the chaser's own last motion
    (kept when it stood still)."""
    c = np.asarray(chaser_positions, dtype=np.float64)
    r = np.asarray(runner_positions, dtype=np.float64)
    out = np.empty(len(c))
    out[0] = initial_gaze
    for i in range(1, len(c)):
        out[i] = oracle_gaze_step(
            c[i - 1, 0], c[i - 1, 1], c[i, 0], c[i, 1], r[i, 0], r[i, 1], out[i - 1], oracle_range
        )
    return out


def first_detection(
    city: City,
    chaser: Trajectory,
    runner_positions: np.ndarray,
    fov_deg: float = 45.0,
    view_range: float = math.inf,
    gaze_rule: str = "action",
    oracle_range: float = 0.4,
) -> int | None:
    """The step ``1..T`` at which the env would detect the runner, or ``None``.

    ``gaze_rule="action"`` uses the chaser's own recorded gaze; ``"oracle"`` recomputes it with
    :func:`oracle_gaze` from the runner's true positions.
    """
    c = chaser.positions
    r = np.asarray(runner_positions, dtype=np.float64)
    n = min(len(c), len(r))
    if gaze_rule == "oracle":
        g = oracle_gaze(c[:n], r[:n], float(chaser.gazes[0]), oracle_range)
    elif gaze_rule == "action":
        g = chaser.gazes[:n]
    else:
        raise ValueError(f"gaze_rule must be 'action' or 'oracle', got {gaze_rule!r}")
    vis = visible(city, c[1:n], g[1:n], r[1:n], fov_deg, view_range)
    hits = np.flatnonzero(vis)
    return int(hits[0]) + 1 if hits.size else None
