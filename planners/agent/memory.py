"""What a planner agent has seen this episode (:class:`Memory`): its clock, its own positions,
where it saw the chaser, the plan it follows and its gaze.  The agent's shell
(:class:`planners.agent.shell.PlannerAgent`) fills it from the observations; the decision
parts read it and set its plan."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Memory"]


@dataclass
class Memory:
    """What the agent has seen this episode (rebuilt from observations).

    ``own`` holds the agent's positions ``x_0 .. x_t``; ``chaser_seen`` (a runner's) the
    chaser's observed position at each step, ``None`` where it was not seen; ``plan`` the
    positions ``x_{plan_t} ..`` the agent follows; ``gaze`` its current gaze (radians).
    """

    t: int = -1
    own: list[np.ndarray] = field(default_factory=list)
    chaser_seen: list[np.ndarray | None] = field(default_factory=list)
    plan: np.ndarray | None = None  # positions x_{plan_t} .. the agent follows
    plan_t: int = 0
    last_action: np.ndarray | None = None
    gaze: float = 0.0

    def set_plan(self, path: np.ndarray, t: int) -> None:
        """Follow ``path``, whose first position is the agent's at step ``t``."""
        self.plan = path
        self.plan_t = t

    def plan_position(self, t: int) -> np.ndarray | None:
        """The plan's next position after step ``t``; ``None`` without a plan, past its end, or
        when the agent is no longer where the plan put it (knocked off it)."""
        if self.plan is None:
            return None
        i = t - self.plan_t
        if not (0 <= i < len(self.plan) - 1):
            return None
        if np.hypot(*(self.plan[i] - self.own[-1])) > 1e-6:  # knocked off the plan
            return None
        return self.plan[i + 1]

    def observed_chaser_past(self, landmark_xy: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A runner's picture of the chaser's positions ``x^C_0 .. x^C_t``: each step the last
        position it saw (the first one seen before that); a chaser never seen is imagined at a
        landmark drawn from ``rng``."""
        seen = self.chaser_seen
        first = next((p for p in seen if p is not None), None)
        if first is None:  # never seen: imagine it at a random landmark
            first = landmark_xy[rng.integers(len(landmark_xy))]
        past, last = [], first
        for p in seen:
            last = p if p is not None else last
            past.append(last)
        return np.array(past)
