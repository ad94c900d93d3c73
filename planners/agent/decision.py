"""What a decision part of the planner agent returns: the typed :class:`Decision` record of a
level >= 1 decision and the :class:`Move` (the next position aimed at, with that record), the
:class:`DecisionPart` protocol every part follows, and the few observation readings the parts
share."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from planners.agent.config import Role
from planners.agent.memory import Memory
from planners.inference import SMCStep, ess, log_mean_exp
from pursuit_env.city import City
from pursuit_env.state import OBS_GOAL_X, OBS_GOAL_Y

__all__ = ["Decision", "DecisionPart", "Move", "level_stats", "observed_goal", "steps_left"]


class Decision(NamedTuple):
    """One decision of a level >= 1 agent, as a typed record (after BlackJAX's ``SMCInfo``:
    callers read these fields, never re-derive them).

    ``step`` is the inference core's :class:`~planners.inference.SMCStep`: for a chaser its
    ``proposed`` particles are the ``K`` weighted plans (:class:`~planners.models.ChaserSamples`,
    with their ``K x L`` runner samples and visibility counts) and ``particles`` the ``K``
    resampled ones; for a runner ``proposed`` are the ``n_candidates`` candidate paths
    (:class:`~planners.models.RunnerSamples`, with their ``M`` imagined chasers each) and one
    is resampled.  ``log_z``, ``ess`` and ``n_weights`` run over the levels whose weights the
    decision holds, outermost first: a chaser's ``(Z^C over K plans, Z^R over K L runner
    samples[, Z^C over their K L inner_M imagined chasers, level >= 2])``, a runner's ``(Z^R
    over its candidates, Z^C over their n M imagined chasers)``.
    """

    role: Role
    level: int
    t: int
    step: SMCStep
    log_z: tuple[float, ...]
    ess: tuple[float, ...]
    n_weights: tuple[int, ...]
    chosen: int
    gaze: float | None

    @property
    def fractional_ess(self) -> tuple[float, ...]:
        """``ess / n_weights`` per level."""
        return tuple(e / n for e, n in zip(self.ess, self.n_weights, strict=True))


def level_stats(
    step: SMCStep, *inner: np.ndarray | None
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[int, ...]]:
    """``(log Z, ESS, count)`` per level: the SMC step's own, then one per array of inner log
    weights (any shape; ``None`` ends the list; all-zero weights give ``(-inf, 0)``)."""
    log_z, esss, counts = [step.log_z], [step.ess], [step.log_weights.size]
    for lw in inner:
        if lw is None:
            break
        flat = np.asarray(lw, dtype=np.float64).reshape(-1)
        log_z.append(float(log_mean_exp(flat)))
        esss.append(ess(flat))
        counts.append(flat.size)
    return tuple(log_z), tuple(esss), tuple(counts)


class Move(NamedTuple):
    """A decision part's answer at step ``t``: the position ``x_{t+1}`` it aims at and the
    typed record of the decision it made there (``None`` when it followed an earlier plan, or
    for a level-0 agent, which keeps no record)."""

    target: np.ndarray
    decision: Decision | None


class DecisionPart(Protocol):
    """One role and level family of the planner agent.  ``decide`` reads the observation and
    the agent's memory (it may set the memory's plan) and draws only from ``rng``, the agent's
    generator; ``gaze_follows_motion`` says whether the agent looks along its move (else the
    decision's ``gaze``); ``close`` frees what the part holds (a worker pool)."""

    gaze_follows_motion: bool

    def decide(self, obs: np.ndarray, t: int, mem: Memory, rng: np.random.Generator) -> Move: ...

    def close(self) -> None: ...


def observed_goal(obs: np.ndarray, city: City) -> np.ndarray:
    """The runner's goal from its observation: the observation holds it in float32, so the
    exact landmark it names (the point itself when it names none)."""
    p = obs[OBS_GOAL_X : OBS_GOAL_Y + 1].astype(np.float64)
    d = np.hypot(*(city.landmark_xy - p).T)
    i = int(np.argmin(d))
    return city.landmark_xy[i].copy() if d[i] < 1e-5 else p


def steps_left(horizon: int, t: int) -> int:
    """Steps of a plan made at ``t`` (at least one)."""
    return max(horizon - t, 1)
