"""The level >= 1 runner's decision part (smarter, smartest, ...): ``n_candidates`` RRT paths
to its goal, each weighted by its risk over ``M`` imagined level-(k-1) chasers from the
chaser's observed past (:meth:`planners.models.PlanningModel.runner_risk`), one followed,
drawn by weight: one SMC step of the inference core with ``n = 1``.

It plans once (``replan_every=None``, the paper's code and the chaser's model of it), or again
every ``replan_every`` steps; between plans it follows the one it holds and makes no new
decision.  It looks along its motion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planners.agent.config import AgentConfig
from planners.agent.decision import Decision, Move, level_stats, observed_goal, steps_left
from planners.agent.memory import Memory
from planners.inference import smc_step
from planners.models import PlanningModel, RunnerSamples, Situation
from pursuit_env.city import City

__all__ = ["ReasoningRunner"]


class ReasoningRunner:
    """The decision part of a level-``level`` runner (``level >= 1``); a
    :class:`~planners.agent.decision.Decision` at each (re)plan."""

    gaze_follows_motion = True

    def __init__(self, level: int, city: City, config: AgentConfig, model: PlanningModel) -> None:
        self.level = level
        self.city = city
        self.config = config
        self.model = model

    def decide(self, obs: np.ndarray, t: int, mem: Memory, rng: np.random.Generator) -> Move:
        cfg = self.config
        due = cfg.replan_every is not None and (t - mem.plan_t) >= cfg.replan_every
        nxt = mem.plan_position(t)
        if nxt is not None and not due:
            return Move(nxt, None)
        pos = mem.own[-1]
        goal = observed_goal(obs, self.city)
        n = cfg.n_candidates
        past = np.array(mem.own[:-1]).reshape(t, 2)

        def propose(_: Any, rng: np.random.Generator) -> tuple[RunnerSamples, np.ndarray]:
            futures = self.model.sampler.sample_many(
                np.broadcast_to(pos, (n, 2)),
                np.broadcast_to(goal, (n, 2)),
                steps_left(cfg.max_cycles, t) + 1,
                rng,
            )
            candidates = np.concatenate([np.broadcast_to(past, (n, t, 2)), futures], axis=1)
            sit = Situation(t, mem.observed_chaser_past(self.city.landmark_xy, rng))
            out = self.model.runner_risk(sit, candidates, self.level - 1, cfg.M, rng)
            return out, out.log_weights

        step = smc_step(None, propose, rng, n=1)
        samples: RunnerSamples = step.proposed
        assert samples.imagined_log_weights is not None
        pick = int(step.ancestors[0])
        mem.set_plan(samples.paths[pick, t:], t)
        log_z, esss, counts = level_stats(step, samples.imagined_log_weights)
        decision = Decision("runner", self.level, t, step, log_z, esss, counts, pick, None)
        return Move(samples.paths[pick, t + 1], decision)

    def close(self) -> None:
        """Nothing to free."""
