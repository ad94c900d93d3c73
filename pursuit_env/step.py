"""One step of the pursuit world as plain functions over immutable states.

One step is :func:`pursuit_env.validation.validate_actions` followed by
:func:`transition_with_observations` (what the env's ``step`` calls): the compiled batch step
:func:`pursuit_env.step_kernels.step_batch` for one world, whose template is

    move agents -> gaze -> observe -> detect -> reward -> terminate/truncate
    (-> infos, built by the adapter)

:func:`move_agents`, :func:`observe` and :func:`episode_done` run single stages of it on their
own (for planning agents and tests); :func:`observations` gives the observations of a state (the
env's reset).  The PettingZoo class in :mod:`pursuit_env.pursuit_v0` only translates dicts,
spaces and rendering; a planner can use these functions without the env.
"""

from __future__ import annotations

import numpy as np

from pursuit_env.city_arrays import CityArrays
from pursuit_env.config import EnvConfig
from pursuit_env.state import OBS_DIM, StepOutcome, WorldState, freeze
from pursuit_env.step_kernels import (
    done_kernel,
    move_kernel,
    observe_kernel,
    sees_kernel,
    transition_kernel,
)

__all__ = ["move_agents", "observe", "episode_done", "transition_with_observations", "observations"]


def _own_arrays(config: EnvConfig) -> CityArrays:
    """The city's arrays with scratch of this call's own."""
    return config.arrays._replace(touches=np.empty(config.arrays.touches.shape[0]))


def move_agents(config: EnvConfig, state: WorldState, actions: np.ndarray) -> np.ndarray:
    """New ``(2, 2)`` positions after the moves ``actions[:, :2]`` (both agents, one kernel).

    Rule: an agent at ``p`` with velocity ``v`` (rescaled to norm 1 when longer) moves to
    ``p + speed * v``; if that straight segment leaves the bounds it is cut at the border; if it
    passes strictly inside a building, the agent moves the largest free fraction of it, less
    :data:`~pursuit_env.config.WALL_BACKOFF`.  No sliding along walls.  The runner does not
    move once within :data:`~pursuit_env.config.GOAL_RADIUS` of its goal, and a move ending
    within it lands exactly on the goal.
    """
    ca = _own_arrays(config)
    out = np.empty((2, 2))
    move_kernel(
        out,
        np.asarray(state.positions, dtype=np.float64),
        np.ascontiguousarray(actions, dtype=np.float64),
        config.kernel_params,
        np.asarray(state.goal, dtype=np.float64),
        ca,
        np.empty(ca.touches.shape[0]),
    )
    return out


def observe(config: EnvConfig, positions: np.ndarray, gaze: np.ndarray) -> tuple[bool, bool]:
    """``(chaser_sees_runner, runner_sees_chaser)`` at the given positions and gazes.

    The chaser sees the runner exactly when :func:`pursuit_env.geometry.visible` says so (the
    same compiled rule, :func:`pursuit_env.geometry.visible_pair`); the runner sees the
    chaser iff ``runner_observes_chaser``.
    """
    seen = sees_kernel(
        np.asarray(positions, dtype=np.float64),
        np.asarray(gaze, dtype=np.float64),
        config.kernel_params,
        _own_arrays(config),
    )
    return bool(seen), config.runner_observes_chaser


def episode_done(config: EnvConfig, t: int, detected: bool) -> tuple[bool, bool]:
    """``(terminated, truncated)``: terminated on detection; otherwise truncated at
    ``t == max_cycles`` (never both)."""
    term, trunc = done_kernel(int(t), bool(detected), config.max_cycles)
    return bool(term), bool(trunc)


def transition_with_observations(
    config: EnvConfig, state: WorldState, actions: np.ndarray
) -> tuple[StepOutcome, np.ndarray, np.ndarray]:
    """One step of the world from validated ``(2, 3)`` float64 actions (see
    :func:`pursuit_env.validation.validate_actions`): move -> gaze -> observe -> detect ->
    reward -> terminate/truncate, and the two new observations (chaser, runner), in one
    compiled call (the batch kernel :func:`~pursuit_env.step_kernels.step_batch` with one
    world, which the vector env runs with N).  This is the env's step.  Pure: ``state`` is not
    modified."""
    positions, gaze, obs, sees, detected, rc, rr, term, trunc, at_goal = transition_kernel(
        state.positions,
        state.gaze,
        state.goal,
        np.ascontiguousarray(actions, dtype=np.float64),
        state.t,
        state.at_goal,
        config.kernel_params,
        config.resolved_city.landmark_xy,
        config.arrays,
    )
    freeze(positions, gaze)
    new = WorldState(
        positions, gaze, state.goal, state.goal_name, state.t + 1, bool(detected), bool(at_goal)
    )
    outcome = StepOutcome(
        new,
        bool(sees),
        config.runner_observes_chaser,
        (float(rc), float(rr)),
        bool(term),
        bool(trunc),
    )
    return outcome, obs[0], obs[1]


def observations(
    state: WorldState, chaser_sees_runner: bool, runner_sees_chaser: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The two float32 ``(14,)`` observations ``(chaser, runner)`` of ``state``.

    The other agent's entries (10-13) are zeros unless it is observed (entry 9 = 1).
    """
    obs = np.empty((2, OBS_DIM), dtype=np.float32)
    # writable copies of the (read-only) state arrays: the kernel's one specialization, the
    # one step_batch uses (numba compiles read-only arrays separately)
    observe_kernel(
        obs,
        np.array(state.positions, dtype=np.float64),
        np.array(state.gaze, dtype=np.float64),
        np.array(state.goal, dtype=np.float64),
        state.t,
        bool(chaser_sees_runner),
        bool(runner_sees_chaser),
    )
    return obs[0], obs[1]
