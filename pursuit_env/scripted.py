"""Simple scripted policies implementing the :class:`~pursuit_env.core.Agent` interface
(``reset(seed)``, ``act(observation, info) -> action``): baselines, default Gym opponents and
the demo's players."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from pursuit_env import core
from pursuit_env.core import (
    OBS_GOAL_X,
    OBS_GOAL_Y,
    OBS_OTHER_SEEN,
    OBS_OTHER_X,
    OBS_OTHER_Y,
    OBS_X,
    OBS_Y,
)

__all__ = ["GreedyAgent", "RandomAgent", "normalize_role"]


def normalize_role(role: str) -> str:
    """``"chaser"``/``"chaser_0"`` -> ``"chaser"``, same for the runner; else ``ValueError``."""
    names = {"chaser": "chaser", core.CHASER: "chaser", "runner": "runner", core.RUNNER: "runner"}
    if role not in names:
        raise ValueError(f"role must be 'chaser' or 'runner', got {role!r}")
    return names[role]


def _velocity_toward(
    px: float, py: float, tx: float, ty: float, speed: float
) -> tuple[float, float]:
    """Velocity (fraction of ``speed``, norm <= 1) that reaches (tx, ty) or heads straight to it."""
    dx, dy = (tx - px) / speed, (ty - py) / speed
    n = math.hypot(dx, dy)
    if n > 1.0:
        dx, dy = dx / n, dy / n
    return dx, dy


class GreedyAgent:
    """Head straight for a target, no path planning (gets stuck on walls in the way).

    * ``role="runner"``: the target is its goal (from the observation); the last step lands on
      it.
    * ``role="chaser"``: the target is the observed runner if seen, else ``centre`` (default: the
      centre of the unit square).  It gazes at the observed runner, else along its motion; once
      it stops moving (arrived or stuck) it sweeps its gaze by ``fov_deg`` per step.

    Deterministic: ``reset(seed)`` only clears the per-episode memory.
    """

    def __init__(
        self,
        role: str,
        speed: float = core.DEFAULT_SPEED,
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
        px, py = float(obs[OBS_X]), float(obs[OBS_Y])
        if self.role == "runner":
            vx, vy = _velocity_toward(px, py, obs[OBS_GOAL_X], obs[OBS_GOAL_Y], self.speed)
            return np.array([vx, vy, 0.0], dtype=np.float32)
        if obs[OBS_OTHER_SEEN] > 0.5:
            tx, ty = float(obs[OBS_OTHER_X]), float(obs[OBS_OTHER_Y])
            gaze = math.atan2(ty - py, tx - px)
        else:
            tx, ty = self.centre
            stuck = self._last is not None and self._last == (px, py)
            if stuck or math.hypot(tx - px, ty - py) < 1e-9:
                gaze = self._gaze + self.fov
            else:
                gaze = math.atan2(ty - py, tx - px)
        gaze = (gaze + math.pi) % (2 * math.pi) - math.pi
        self._gaze = gaze
        self._last = (px, py)
        vx, vy = _velocity_toward(px, py, tx, ty, self.speed)
        return np.array([vx, vy, np.clip(gaze / math.pi, -1.0, 1.0)], dtype=np.float32)


class RandomAgent:
    """Uniformly random actions in the action space, from its own seeded Generator."""

    def __init__(self, action_space: spaces.Box | None = None, seed: int | None = None) -> None:
        self.action_space = action_space if action_space is not None else core.action_space()
        if not isinstance(self.action_space, spaces.Box):
            raise TypeError(f"action_space must be a gymnasium Box, got {self.action_space!r}")
        self._rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        low, high = self.action_space.low, self.action_space.high
        return self._rng.uniform(low, high).astype(self.action_space.dtype)
