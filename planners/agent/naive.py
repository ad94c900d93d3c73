"""The level-0 (naive) decision parts: follow one RRT path to a goal, keep no record.

* chaser: goal ~ Uniform(landmarks), one RRT path from its position, a new goal on arrival;
* runner: one RRT path from its position to its observed goal, followed; it stands at the goal.

Both look along their motion.
"""

from __future__ import annotations

import numpy as np

from planners.agent.config import AgentConfig
from planners.agent.decision import Move, observed_goal, steps_left
from planners.agent.memory import Memory
from planners.models import PlanningModel
from pursuit_env.city import City

__all__ = ["NaiveChaser", "NaiveRunner"]


class _FollowPlan:
    """Follows its plan while it can; else plans one RRT path from the agent's position to
    :meth:`_goal` (over the steps left) and follows that, or stands still when there is no
    goal to go to."""

    gaze_follows_motion = True

    def __init__(self, city: City, config: AgentConfig, model: PlanningModel) -> None:
        self.city = city
        self.config = config
        self.model = model

    def _goal(
        self, obs: np.ndarray, pos: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray | None:
        raise NotImplementedError

    def decide(self, obs: np.ndarray, t: int, mem: Memory, rng: np.random.Generator) -> Move:
        nxt = mem.plan_position(t)
        if nxt is not None:
            return Move(nxt, None)
        pos = mem.own[-1]
        goal = self._goal(obs, pos, rng)
        if goal is None:
            return Move(pos, None)
        path = self.model.sampler.sample_many(
            pos[None], goal[None], steps_left(self.config.max_cycles, t) + 1, rng
        )[0]
        mem.set_plan(path, t)
        return Move(path[1], None)

    def close(self) -> None:
        """Nothing to free."""


class NaiveChaser(_FollowPlan):
    """Level-0 chaser: a goal drawn uniformly from the landmarks for each new plan."""

    def _goal(self, obs: np.ndarray, pos: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return self.city.landmark_xy[rng.integers(len(self.city.landmark_names))]


class NaiveRunner(_FollowPlan):
    """Level-0 runner: its observed goal; once there it stands still."""

    def _goal(
        self, obs: np.ndarray, pos: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray | None:
        goal = observed_goal(obs, self.city)
        return None if np.hypot(*(goal - pos)) <= 1e-9 else goal
