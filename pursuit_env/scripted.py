"""Simple scripted policies implementing the :class:`~pursuit_env.agent.Agent` interface
(``reset(seed)``, ``act(observation, info) -> action``): baselines, default Gym opponents and
the demo's players."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np
from gymnasium import spaces

from pursuit_env import state
from pursuit_env.config import CHASER, DEFAULT_SPEED, RUNNER
from pursuit_env.errors import ConfigError
from pursuit_env.kernel_cache import LEAF
from pursuit_env.state import (
    OBS_GOAL_X,
    OBS_GOAL_Y,
    OBS_OTHER_SEEN,
    OBS_OTHER_X,
    OBS_OTHER_Y,
    OBS_X,
    OBS_Y,
)

__all__ = [
    "GreedyAgent",
    "GreedyMemory",
    "RandomAgent",
    "normalize_role",
    "greedy_action",
    "greedy_batch",
    "greedy_memory",
]


def normalize_role(role: str) -> str:
    """``"chaser"``/``"chaser_0"`` -> ``"chaser"``, same for the runner; else ``ConfigError``."""
    names = {"chaser": "chaser", CHASER: "chaser", "runner": "runner", RUNNER: "runner"}
    if role not in names:
        raise ConfigError(f"role must be 'chaser' or 'runner', got {role!r}")
    return names[role]


@numba.njit(**LEAF)
def _velocity_toward(
    px: float, py: float, tx: float, ty: float, speed: float
) -> tuple[float, float]:
    """Velocity (fraction of ``speed``, norm <= 1) that reaches (tx, ty) or heads straight to it."""
    dx, dy = (tx - px) / speed, (ty - py) / speed
    n = math.hypot(dx, dy)
    if n > 1.0:
        dx, dy = dx / n, dy / n
    return dx, dy


@numba.njit(**LEAF)
def greedy_action(
    obs: np.ndarray,
    runner: bool,
    speed: float,
    cx: float,
    cy: float,
    fov: float,
    has_last: bool,
    lx: float,
    ly: float,
    last_gaze: float,
) -> tuple[float, float, float, float]:
    """The rule of :class:`GreedyAgent` (compiled; the agent and the vector env's batched
    scripted opponent both call it): from the agent's observation and memory (its previous
    position ``(lx, ly)`` if ``has_last``, its previous gaze angle), returns
    ``(vx, vy, gaze action, new gaze angle)``."""
    px, py = float(obs[OBS_X]), float(obs[OBS_Y])
    if runner:
        vx, vy = _velocity_toward(px, py, float(obs[OBS_GOAL_X]), float(obs[OBS_GOAL_Y]), speed)
        return vx, vy, 0.0, last_gaze
    if obs[OBS_OTHER_SEEN] > 0.5:
        tx, ty = float(obs[OBS_OTHER_X]), float(obs[OBS_OTHER_Y])
        gaze = math.atan2(ty - py, tx - px)
    else:
        tx, ty = cx, cy
        stuck = has_last and lx == px and ly == py
        if stuck or math.hypot(tx - px, ty - py) < 1e-9:
            gaze = last_gaze + fov
        else:
            gaze = math.atan2(ty - py, tx - px)
    gaze = (gaze + math.pi) % (2 * math.pi) - math.pi
    vx, vy = _velocity_toward(px, py, tx, ty, speed)
    return vx, vy, min(max(gaze / math.pi, -1.0), 1.0), gaze


class GreedyMemory(NamedTuple):
    """The per-world memory of :func:`greedy_batch`, for ``N`` worlds (a ``NamedTuple``, so
    numba passes it as one value): ``has_last`` bool ``(N,)`` (a previous position is known),
    ``last`` float64 ``(N, 2)`` (that position), ``last_gaze`` float64 ``(N,)`` (the previous
    gaze angle).  The kernel updates the arrays in place."""

    has_last: np.ndarray
    last: np.ndarray
    last_gaze: np.ndarray


def greedy_memory(n: int) -> GreedyMemory:
    """A fresh :class:`GreedyMemory` of ``n`` worlds (nothing remembered, gaze 0)."""
    return GreedyMemory(np.zeros(n, dtype=np.bool_), np.zeros((n, 2)), np.zeros(n))


@numba.njit(**LEAF)
def greedy_batch(
    obs: np.ndarray,
    rows: np.ndarray,
    runner: bool,
    speed: float,
    cx: float,
    cy: float,
    fov: float,
    memory: GreedyMemory,
    out: np.ndarray,
) -> None:
    """:func:`greedy_action` for every world ``k`` with ``rows[k]``: reads the observations
    ``obs (N, 14)``, updates ``memory``, writes float32 actions into ``out (N, 3)``."""
    has_last, last, last_gaze = memory.has_last, memory.last, memory.last_gaze
    for k in range(obs.shape[0]):
        if not rows[k]:
            continue
        vx, vy, g, gaze = greedy_action(
            obs[k], runner, speed, cx, cy, fov, has_last[k], last[k, 0], last[k, 1],
            last_gaze[k],
        )  # fmt: skip
        out[k, 0] = vx
        out[k, 1] = vy
        out[k, 2] = g
        if not runner:
            last_gaze[k] = gaze
            last[k, 0] = float(obs[k, OBS_X])
            last[k, 1] = float(obs[k, OBS_Y])
            has_last[k] = True


class GreedyAgent:
    """Head straight for a target, no path planning (gets stuck on walls in the way).

    * ``role="runner"``: the target is its goal (from the observation); the last step lands on
      it.
    * ``role="chaser"``: the target is the observed runner if seen, else ``centre`` (default: the
      centre of the unit square).  It gazes at the observed runner, else along its motion; once
      it stops moving (arrived or stuck) it sweeps its gaze by ``fov_deg`` per step.

    Deterministic: ``reset(seed)`` only clears the per-episode memory.  The rule is the
    compiled :func:`greedy_action`.
    """

    def __init__(
        self,
        role: str,
        speed: float = DEFAULT_SPEED,
        centre: tuple[float, float] = (0.5, 0.5),
        fov_deg: float = 45.0,
    ) -> None:
        self.role = normalize_role(role)
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be finite and > 0, got {speed}")
        self.speed = float(speed)
        self.centre = (float(centre[0]), float(centre[1]))
        self.fov = math.radians(fov_deg)
        self._last: tuple[float, float] | None = None
        self._gaze = 0.0

    def reset(self, seed: int | None = None) -> None:
        self._last = None
        self._gaze = 0.0

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        lx, ly = self._last if self._last is not None else (0.0, 0.0)
        vx, vy, g, gaze = greedy_action(
            obs, self.role == "runner", self.speed, self.centre[0], self.centre[1], self.fov,
            self._last is not None, lx, ly, self._gaze,
        )  # fmt: skip
        if self.role == "chaser":
            self._gaze = gaze
            self._last = (float(obs[OBS_X]), float(obs[OBS_Y]))
        return np.array([vx, vy, g], dtype=np.float32)


class RandomAgent:
    """Uniformly random actions in the action space, from its own seeded Generator."""

    def __init__(self, action_space: spaces.Box | None = None, seed: int | None = None) -> None:
        self.action_space = action_space if action_space is not None else state.action_space()
        if not isinstance(self.action_space, spaces.Box):
            raise TypeError(f"action_space must be a gymnasium Box, got {self.action_space!r}")
        self._rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        low, high = self.action_space.low, self.action_space.high
        return self._rng.uniform(low, high).astype(self.action_space.dtype)
