"""The planner agent's shell, :class:`PlannerAgent`: it checks each observation, keeps the
agent's memory of the episode (:class:`~planners.agent.memory.Memory`) and its generator,
turns a target position into an action, and delegates the decision to the part of its role and
level (:func:`decision_part`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planners.agent.chaser import ReasoningChaser
from planners.agent.config import AgentConfig, Role
from planners.agent.decision import Decision, DecisionPart
from planners.agent.memory import Memory
from planners.agent.moves import robust_velocity
from planners.agent.naive import NaiveChaser, NaiveRunner
from planners.agent.overlays import decision_overlays
from planners.agent.paths import get_path_bank, make_path_sampler
from planners.agent.runner import ReasoningRunner
from planners.errors import EnvMismatchError, ObservationError
from planners.models import PlanningModel
from pursuit_env.city import City
from pursuit_env.state import (
    OBS_DIM,
    OBS_GAZE_COS,
    OBS_GAZE_SIN,
    OBS_OTHER_SEEN,
    OBS_OTHER_X,
    OBS_OTHER_Y,
    OBS_ROLE,
    OBS_T,
    OBS_X,
    OBS_Y,
)

__all__ = ["PlannerAgent", "decision_part"]

_MOVE_TOLERANCE = 1e-5  # observed positions are float32: a move may exceed the speed by this


def decision_part(
    role: Role,
    level: int,
    city: City,
    config: AgentConfig,
    model: PlanningModel,
    runner_start: np.ndarray | None,
) -> DecisionPart:
    """The decision part of ``role`` at ``level``: naive (level 0), or the reasoning chaser or
    runner (level >= 1)."""
    if level == 0:
        return (NaiveRunner if role == "runner" else NaiveChaser)(city, config, model)
    if role == "runner":
        return ReasoningRunner(level, city, config, model)
    return ReasoningChaser(level, city, config, model, runner_start)


def _angle_to_action(angle: float) -> float:
    return float(((angle + math.pi) % (2 * math.pi) - math.pi) / math.pi)


class PlannerAgent:
    """One agent of any role and level; see :mod:`planners.agents`.  Build with
    :func:`planners.agents.make_agent`.

    ``decision`` is the typed record of the last level >= 1 decision (:class:`Decision`, or
    ``None``); :meth:`overlays` draws it.  ``model`` is its planning model
    (:class:`~planners.models.PlanningModel`, with the path sampler and the path bank),
    ``rng`` the generator every draw comes from.
    """

    def __init__(self, role: Role, level: int, city: City, config: AgentConfig) -> None:
        self.role: Role = role
        self.level = level
        self.city = city
        self.config = config
        sampler = make_path_sampler(city, config)
        bank = get_path_bank(city, config, sampler)
        self.model = PlanningModel(city, sampler, config.model, config.max_cycles, bank)
        runner_start = city.landmark(config.runner_start) if config.runner_start else None
        self._part = decision_part(role, level, city, config, self.model, runner_start)
        self.rng = np.random.default_rng()
        self.decision: Decision | None = None
        self._mem = Memory()

    @property
    def parallel_safe(self) -> bool:
        """Whether :meth:`act` may run at the same time as another agent's in other threads
        (the batched role env's opponents, one agent per world): it shares no mutable state
        with them. True for the compiled RRT backend without a process pool or a path bank;
        OMPL's random numbers are global, a pool and a bank are shared."""
        c = self.config
        return c.rrt_backend == "compiled" and c.workers == 1 and c.runner_path_bank is None

    # -- the agent interface ---------------------------------------------------------------
    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start a new episode; ``seed`` fixes every draw the agent makes."""
        self.rng = np.random.default_rng(seed)
        self._mem = Memory()
        self.decision = None

    def act(self, observation: np.ndarray, info: dict[str, Any] | None = None) -> np.ndarray:
        """The action for this observation (``Box(-1, 1, (3,))``: velocity / speed, gaze / pi).

        Raises
        ------
        ObservationError
            For an observation of the wrong shape, with NaN/inf entries, of the other role, or
            out of step order.
        EnvMismatchError
            When the observation shows that the env is not the one the agent was built for: a
            step beyond the agent's horizon, or an own move longer than the agent's speed.
        """
        obs = self._check_observation(observation)
        t = int(round(obs[OBS_T]))
        mem = self._mem
        if t == mem.t and mem.last_action is not None:
            return mem.last_action.copy()
        if t < mem.t or (t > 0 and mem.t < 0) or t > mem.t + 1:
            if t != 0:
                raise ObservationError(
                    f"observation at step {t} but the agent last acted at step {mem.t}; "
                    "call reset() at the start of each episode and act on every step"
                )
            self._mem = mem = Memory()
        self._observe(obs, info, t)
        self._check_own_move()
        if t >= self.config.max_cycles:
            action = np.array([0.0, 0.0, _angle_to_action(mem.gaze)], dtype=np.float32)
        else:
            target, decision = self._part.decide(obs, t, mem, self.rng)
            if decision is not None:
                self.decision = decision
                if decision.gaze is not None:
                    mem.gaze = decision.gaze
            action = self._action_towards(target)
        mem.last_action = action
        return action.copy()

    def close(self) -> None:
        """Shut the worker pool down, if the agent has one (also done at garbage collection)."""
        self._part.close()

    def overlays(self, max_paths: int = 32) -> dict[str, Any]:
        """Env render overlays of the last decision (imagined runner positions and paths,
        the chosen plan), as ``{key: pursuit_env.render.Overlay}``; drawn from
        :attr:`decision` alone (:func:`planners.agent.overlays.decision_overlays`)."""
        return decision_overlays(self.decision, max_paths)

    # -- observations ------------------------------------------------------------------------
    def _check_observation(self, observation: Any) -> np.ndarray:
        try:
            obs = np.asarray(observation, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ObservationError(f"observation must be a numeric array: {exc}") from None
        if obs.shape != (OBS_DIM,):
            raise ObservationError(f"observation must have shape ({OBS_DIM},), got {obs.shape}")
        bad = ~np.isfinite(obs)
        if bad.any():
            raise ObservationError(
                f"observation has non-finite entries at indices {np.flatnonzero(bad).tolist()}"
            )
        role = "runner" if obs[OBS_ROLE] > 0.5 else "chaser"
        if role != self.role:
            raise ObservationError(f"a {self.role} agent was given the {role}'s observation")
        t = obs[OBS_T]
        if t < 0 or t != round(t):
            raise ObservationError(f"observation step must be an integer >= 0, got {t}")
        if t > self.config.max_cycles:
            raise EnvMismatchError(
                f"observation at step {int(t)} but the agent's horizon is "
                f"{self.config.max_cycles}: the env runs longer than the agent was built for "
                "(build it with make_agent(..., env=env) or the env's max_cycles)"
            )
        return obs

    def _check_own_move(self) -> None:
        own = self._mem.own
        if len(own) < 2:
            return
        moved = float(np.hypot(*(own[-1] - own[-2])))
        if moved > self.config.speed + _MOVE_TOLERANCE:
            raise EnvMismatchError(
                f"the agent moved {moved:.6g} in one step but its speed is "
                f"{self.config.speed:.6g}: the env is faster than the agent was built for "
                "(build it with make_agent(..., env=env) or the env's speed)"
            )

    # -- memory ------------------------------------------------------------------------------
    def _observe(self, obs: np.ndarray, info: dict[str, Any] | None, t: int) -> None:
        mem = self._mem
        mem.t = t
        if info is not None and "position" in info:  # exact float64: always free
            pos = np.asarray(info["position"], dtype=np.float64).copy()
        else:
            pos = self._free(obs[OBS_X : OBS_Y + 1].copy())
        mem.own.append(pos)
        if self.role == "runner":
            seen = obs[OBS_OTHER_SEEN] > 0.5
            other = obs[OBS_OTHER_X : OBS_OTHER_Y + 1]
            mem.chaser_seen.append(self._free(other.copy()) if seen else None)
        if t == 0:
            g = obs[OBS_GAZE_COS : OBS_GAZE_SIN + 1]
            mem.gaze = float(math.atan2(g[1], g[0]))

    def _free(self, p: np.ndarray) -> np.ndarray:
        """Observations are float32: nudge a point that rounding put inside a wall back out."""
        if not self.city.in_building(p):
            return p
        from shapely import Point

        fp = self.city.footprint
        b = fp.boundary.interpolate(fp.boundary.project(Point(p)))
        out = np.array([b.x, b.y])
        step = out - p
        return out + 1e-9 * step / max(np.hypot(*step), 1e-15)

    # -- action ------------------------------------------------------------------------------
    def _action_towards(self, target: np.ndarray) -> np.ndarray:
        pos = self._mem.own[-1]
        step = (np.asarray(target, dtype=np.float64) - pos) / self.config.speed
        norm = float(np.hypot(*step))
        if norm > 1.0:  # planner steps have length speed; guard float round-off
            step /= norm
        if self._part.gaze_follows_motion and norm > 1e-12:
            self._mem.gaze = float(math.atan2(step[1], step[0]))
        action = np.array([step[0], step[1], _angle_to_action(self._mem.gaze)], dtype=np.float32)
        if self.config.robust_actions:
            action[:2] = robust_velocity(self.city, pos, target, action[:2], self.config.speed)
        return action
