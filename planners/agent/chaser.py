"""The level >= 1 chaser's decision part (smart, smartest, ...): one SMC step of the inference
core over its own moves every step, and a gaze at its belief about the runner.

``K`` plans from its true position, each weighted by ``L`` level-(k-1) runner samples
(:meth:`planners.models.PlanningModel.chaser`, drawn by the
:class:`~planners.agent.evaluator.ChaserEvaluator`), ``K`` ancestors resampled by weight; the
move is the next position of the first one.  With ``gaze="belief"`` it looks where the most
belief mass is in sight (:func:`belief_gaze`), with ``gaze="mean"`` along the weighted-mean
direction of its belief (:func:`mean_gaze`), else (or when neither gives a direction) along its
move.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planners.agent.config import AgentConfig
from planners.agent.decision import Decision, Move, level_stats
from planners.agent.evaluator import ChaserEvaluator
from planners.agent.memory import Memory
from planners.inference import normalized_weights, smc_step
from planners.models import ChaserSamples, PlanningModel, Situation
from pursuit_env.city import City
from pursuit_env.geometry import visible

__all__ = ["ReasoningChaser", "belief_gaze", "mean_gaze"]


def belief_gaze(
    city: City,
    position: np.ndarray,
    targets: np.ndarray,
    log_w: np.ndarray,
    fov_deg: float,
    view_range: float,
    n_directions: int = 64,
) -> float | None:
    """The gaze that sees the most belief mass: among directions toward the heaviest samples
    and an even grid, the one whose cone (with line of sight) holds the largest total weight
    of ``targets``; ``None`` when no sample can be seen in any direction."""
    w = normalized_weights(log_w)
    d = targets - position
    top = np.argsort(-w, kind="stable")[:n_directions]
    cand = np.concatenate(
        [np.arctan2(d[top, 1], d[top, 0]), np.linspace(-math.pi, math.pi, 32, endpoint=False)]
    )
    for rng_ in (view_range, math.inf):
        vis = visible(city, position, cand[:, None], targets[None, :], fov_deg, rng_)
        score = vis.astype(np.float64) @ w
        if score.max() > 0:
            return float(cand[int(np.argmax(score))])
    return None


def mean_gaze(position: np.ndarray, targets: np.ndarray, log_w: np.ndarray) -> float | None:
    """The weighted-mean direction of the belief: the angle of ``sum_i w_i u_i``, with ``u_i``
    the unit vector from ``position`` to sample ``i`` (samples at ``position`` count for no
    direction); ``None`` when that sum has no direction (no weight, or directions that cancel
    to within 1e-12)."""
    w = normalized_weights(log_w)
    d = targets - position
    norm = np.hypot(d[:, 0], d[:, 1])
    away = norm > 0.0
    if not away.any():
        return None
    u = d[away] / norm[away, None]
    s = w[away] @ u
    if float(np.hypot(s[0], s[1])) <= 1e-12:
        return None
    return float(math.atan2(s[1], s[0]))


class ReasoningChaser:
    """The decision part of a level-``level`` chaser (``level >= 1``): a new decision, and a
    :class:`~planners.agent.decision.Decision` with its gaze, at every step.  ``runner_start``
    is a known runner start for its model (``None``: Uniform(landmarks))."""

    gaze_follows_motion = False

    def __init__(
        self,
        level: int,
        city: City,
        config: AgentConfig,
        model: PlanningModel,
        runner_start: np.ndarray | None,
    ) -> None:
        self.level = level
        self.city = city
        self.config = config
        self.runner_start = runner_start
        self.evaluator = ChaserEvaluator(city, config, model)

    def decide(self, obs: np.ndarray, t: int, mem: Memory, rng: np.random.Generator) -> Move:
        cfg = self.config
        sit = Situation(t, np.array(mem.own), self.runner_start)

        def propose(situation: Situation, rng: np.random.Generator) -> tuple[ChaserSamples, Any]:
            out = self.evaluator.samples(situation, self.level, rng)
            return out, out.log_weights

        step = smc_step(sit, propose, rng, n=cfg.K)
        samples: ChaserSamples = step.proposed
        chosen = int(step.ancestors[0])
        target = samples.paths[chosen, t + 1]
        runners = samples.runners
        assert runners is not None
        r_logw = runners.log_weights.reshape(-1)
        belief = runners.paths[:, :, t + 1].reshape(-1, 2)
        gaze = None
        if cfg.gaze == "belief" and np.isfinite(r_logw).any():
            mc = cfg.model
            gaze = belief_gaze(self.city, target, belief, r_logw, mc.fov_deg, mc.view_range)
        elif cfg.gaze == "mean" and np.isfinite(r_logw).any():
            gaze = mean_gaze(target, belief, r_logw)
        if gaze is None:
            move = target - mem.own[-1]
            gaze = float(math.atan2(move[1], move[0])) if np.hypot(*move) > 1e-12 else mem.gaze
        log_z, esss, counts = level_stats(step, r_logw, runners.imagined_log_weights)
        decision = Decision("chaser", self.level, t, step, log_z, esss, counts, chosen, gaze)
        return Move(target, decision)

    def close(self) -> None:
        """Shut the evaluator's worker pool down."""
        self.evaluator.close()
