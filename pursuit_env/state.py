"""The world state and the layouts of the env's vectors, with their spaces.

:class:`WorldState` is the full, exact state of one episode; :class:`StepOutcome` is what one
step returns about it.  The vectors an agent or a learner sees are laid out by index constants
defined here once (nobody hard-codes a number):

* action ``[vx, vy, gaze]`` (:data:`ACT_VX`, :data:`ACT_VY`, :data:`ACT_GAZE`), space
  :func:`action_space`;
* observation, 14 floats (:data:`OBS_X` ... :data:`OBS_OTHER_GAZE_SIN`), space
  :func:`observation_space`;
* state, 10 floats (:data:`ST_CHASER_X` ... :data:`ST_DETECTED`), space :func:`state_space`,
  written by :func:`state_rows` (``N`` worlds) and :func:`state_vector` (one state).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from gymnasium import spaces

from pursuit_env.config import EnvConfig

__all__ = [
    "ACT_VX",
    "ACT_VY",
    "ACT_GAZE",
    "ACT_DIM",
    "OBS_X",
    "OBS_Y",
    "OBS_GAZE_COS",
    "OBS_GAZE_SIN",
    "OBS_T",
    "OBS_ROLE",
    "OBS_GOAL_X",
    "OBS_GOAL_Y",
    "OBS_HAS_GOAL",
    "OBS_OTHER_SEEN",
    "OBS_OTHER_X",
    "OBS_OTHER_Y",
    "OBS_OTHER_GAZE_COS",
    "OBS_OTHER_GAZE_SIN",
    "OBS_DIM",
    "ST_CHASER_X",
    "ST_CHASER_Y",
    "ST_CHASER_GAZE_COS",
    "ST_CHASER_GAZE_SIN",
    "ST_RUNNER_X",
    "ST_RUNNER_Y",
    "ST_GOAL_X",
    "ST_GOAL_Y",
    "ST_T",
    "ST_DETECTED",
    "STATE_DIM",
    "WorldState",
    "StepOutcome",
    "freeze",
    "action_space",
    "observation_space",
    "state_space",
    "state_rows",
    "state_vector",
]

# action layout
ACT_VX, ACT_VY, ACT_GAZE = 0, 1, 2
ACT_DIM = 3
# observation layout
OBS_X, OBS_Y = 0, 1
OBS_GAZE_COS, OBS_GAZE_SIN = 2, 3
OBS_T = 4
OBS_ROLE = 5
OBS_GOAL_X, OBS_GOAL_Y = 6, 7
OBS_HAS_GOAL = 8
OBS_OTHER_SEEN = 9
OBS_OTHER_X, OBS_OTHER_Y = 10, 11
OBS_OTHER_GAZE_COS, OBS_OTHER_GAZE_SIN = 12, 13
OBS_DIM = 14
# state layout
ST_CHASER_X, ST_CHASER_Y = 0, 1
ST_CHASER_GAZE_COS, ST_CHASER_GAZE_SIN = 2, 3
ST_RUNNER_X, ST_RUNNER_Y = 4, 5
ST_GOAL_X, ST_GOAL_Y = 6, 7
ST_T = 8
ST_DETECTED = 9
STATE_DIM = 10


# -- state -----------------------------------------------------------------------------------
class WorldState(NamedTuple):
    """The full, exact state of one episode (immutable: the env's states hold read-only
    arrays, and no function of the env modifies a state).

    Per-agent arrays have one row per agent in :data:`~pursuit_env.config.AGENTS` order
    (chaser, runner).
    """

    positions: np.ndarray  # (2, 2) float64
    gaze: np.ndarray  # (2,) float64 radians: chaser gaze, runner heading (0 = +x, CCW)
    goal: np.ndarray  # (2,) float64, the runner's goal position
    goal_name: str  # the runner's goal landmark
    t: int  # steps taken so far
    detected: bool  # did the chaser detect the runner in the last step (ends the episode)
    at_goal: bool  # is the runner at its goal


class StepOutcome(NamedTuple):
    """What :func:`pursuit_env.step.transition_with_observations` returns (with the two
    observations): the next state and everything the adapter reports."""

    state: WorldState
    chaser_sees_runner: bool
    runner_sees_chaser: bool
    rewards: tuple[float, float]  # (chaser, runner)
    terminated: bool
    truncated: bool


def freeze(*arrays: np.ndarray) -> None:
    """Make the arrays of a WorldState read-only, so nobody can change a state in place."""
    for a in arrays:
        a.flags.writeable = False


# -- spaces ----------------------------------------------------------------------------------
def action_space() -> spaces.Box:
    """``Box(-1, 1, (3,), float32)``: ``[vx, vy, gaze]``."""
    return spaces.Box(-1.0, 1.0, shape=(ACT_DIM,), dtype=np.float32)


def observation_space(config: EnvConfig) -> spaces.Box:
    """The ``(14,)`` float32 observation box; position bounds come from the city bounds
    (widened to include 0 where an entry is zeroed when masked)."""
    x0, y0, x1, y1 = config.resolved_city.bounds
    low = np.zeros(OBS_DIM, dtype=np.float64)
    high = np.ones(OBS_DIM, dtype=np.float64)
    low[[OBS_X, OBS_Y]] = x0, y0
    high[[OBS_X, OBS_Y]] = x1, y1
    for ix, iy in ((OBS_GOAL_X, OBS_GOAL_Y), (OBS_OTHER_X, OBS_OTHER_Y)):
        low[[ix, iy]] = min(x0, 0.0), min(y0, 0.0)
        high[[ix, iy]] = max(x1, 0.0), max(y1, 0.0)
    for i in (OBS_GAZE_COS, OBS_GAZE_SIN, OBS_OTHER_GAZE_COS, OBS_OTHER_GAZE_SIN):
        low[i] = -1.0
    high[OBS_T] = config.max_cycles
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def state_space(config: EnvConfig) -> spaces.Box:
    """The ``(10,)`` float32 state box (see :func:`state_rows`): positions within the city
    bounds, the gaze's cos and sin in ``[-1, 1]``, ``t`` in ``[0, max_cycles]``, the detected
    flag in ``[0, 1]``."""
    x0, y0, x1, y1 = config.resolved_city.bounds
    low = np.zeros(STATE_DIM, dtype=np.float64)
    high = np.ones(STATE_DIM, dtype=np.float64)
    for ix, iy in ((ST_CHASER_X, ST_CHASER_Y), (ST_RUNNER_X, ST_RUNNER_Y), (ST_GOAL_X, ST_GOAL_Y)):
        low[[ix, iy]] = x0, y0
        high[[ix, iy]] = x1, y1
    low[[ST_CHASER_GAZE_COS, ST_CHASER_GAZE_SIN]] = -1.0
    high[ST_T] = config.max_cycles
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


# -- the state vector ------------------------------------------------------------------------
def state_rows(
    positions: np.ndarray, gaze: np.ndarray, goal: np.ndarray, t: np.ndarray, detected: np.ndarray
) -> np.ndarray:
    """The float32 ``(N, 10)`` states of ``N`` worlds, from their ``positions (N, 2, 2)``,
    ``gaze (N, 2)``, ``goal (N, 2)``, ``t (N,)`` and ``detected (N,)``: chaser x, y, gaze cos,
    sin; runner x, y; runner goal x, y; t; detected flag (the ``ST_*`` layout).  Each entry is
    its float64 value rounded once to float32; the gaze's cos and sin are ``math.cos`` and
    ``math.sin`` of it, whatever ``N``."""
    g = np.asarray(gaze, dtype=np.float64)[:, 0].tolist()
    out = np.empty((len(g), STATE_DIM), dtype=np.float64)
    out[:, ST_CHASER_X] = positions[:, 0, 0]
    out[:, ST_CHASER_Y] = positions[:, 0, 1]
    out[:, ST_CHASER_GAZE_COS] = [math.cos(v) for v in g]
    out[:, ST_CHASER_GAZE_SIN] = [math.sin(v) for v in g]
    out[:, ST_RUNNER_X] = positions[:, 1, 0]
    out[:, ST_RUNNER_Y] = positions[:, 1, 1]
    out[:, ST_GOAL_X] = goal[:, 0]
    out[:, ST_GOAL_Y] = goal[:, 1]
    out[:, ST_T] = t
    out[:, ST_DETECTED] = detected
    return out.astype(np.float32)


def state_vector(state: WorldState) -> np.ndarray:
    """The float32 ``(10,)`` state of one :class:`WorldState` (a row of :func:`state_rows`)."""
    return state_rows(
        state.positions[None],
        state.gaze[None],
        state.goal[None],
        np.array([state.t]),
        np.array([state.detected]),
    )[0]
