"""Validation of what callers hand the env: seeds and actions (one world or a batch).

Each function returns the value in the form the step takes (a Python int seed, float64
action arrays) or raises the env's typed errors (:mod:`pursuit_env.errors`), naming the agent
and, for a batch, the first bad world.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from pursuit_env.config import AGENTS
from pursuit_env.errors import ActionTypeError, InvalidActionError, InvalidSeedError, SeedTypeError
from pursuit_env.state import ACT_DIM

__all__ = [
    "check_seed",
    "validate_action",
    "validate_actions",
    "validate_action_batch",
    "validate_actions_batch",
]


# -- seeds -----------------------------------------------------------------------------------
def check_seed(seed: Any, what: str = "seed") -> int | None:
    """``seed`` as a Python int (``None`` stays ``None``): a non-negative integer, numpy integers
    included; else :class:`InvalidSeedError` (negative) or :class:`SeedTypeError` (not an
    integer).  Bools are accepted as the ints they are (as Gymnasium's seeding does)."""
    if seed is None:
        return None
    if not isinstance(seed, (int, np.integer)):
        raise SeedTypeError(f"{what} must be None or an integer >= 0, got {seed!r}")
    if seed < 0:
        raise InvalidSeedError(f"{what} must be None or an integer >= 0, got {seed!r}")
    return int(seed)


# -- actions ---------------------------------------------------------------------------------
def _as_numeric_array(agent: str, action: Any) -> np.ndarray:
    if isinstance(action, np.ndarray):
        arr = action
    else:
        try:
            arr = np.asarray(action)
        except (ValueError, TypeError) as exc:  # ragged nested sequences
            raise InvalidActionError(
                f"action of {agent!r} cannot be read as an array of shape (3,): {exc}"
            ) from None
    if arr.dtype.kind not in "iuf":
        raise ActionTypeError(
            f"action of {agent!r} must be real numbers, got dtype {arr.dtype} ({action!r})"
        )
    if arr.shape != (ACT_DIM,):
        raise InvalidActionError(
            f"action of {agent!r} must have shape ({ACT_DIM},) [vx, vy, gaze], got {arr.shape}"
        )
    return arr


def _check_values(agent: str, values: list[float], where: str = "") -> None:
    if all(-1.0 <= v <= 1.0 for v in values):  # False for NaN as well
        return
    if not all(math.isfinite(v) for v in values):
        raise InvalidActionError(f"action of {agent!r}{where} contains NaN or inf: {values}")
    raise InvalidActionError(
        f"action of {agent!r}{where} is outside the action space [-1, 1]^3: {values}"
    )


def validate_action(agent: str, action: Any) -> np.ndarray:
    """Convert one agent's action to a float64 ``(3,)`` array or raise a clear error.

    Any real numeric dtype (ints, float16/32/64) is accepted; strings, objects, bools and
    complex numbers raise :class:`ActionTypeError`; a wrong shape, NaN/inf or a value outside
    ``[-1, 1]`` raise :class:`InvalidActionError`.
    """
    a = _as_numeric_array(agent, action).astype(np.float64)
    _check_values(agent, a.tolist())
    return a


def validate_actions(actions: Any, agents: tuple[str, ...] | list[str] = AGENTS) -> np.ndarray:
    """Check an action dict holds exactly ``agents`` and return a ``(n, 3)`` float64 array
    (rows in ``agents`` order); raises like :func:`validate_action`, naming the agent."""
    if not isinstance(actions, (dict, Mapping)):
        raise InvalidActionError(
            f"actions must be a dict {{agent: action}}, got {type(actions).__name__}"
        )
    n = len(agents)
    out = np.empty((n, ACT_DIM), dtype=np.float64)
    if len(actions) != n:
        _raise_bad_keys(actions, agents)
    for i, agent in enumerate(agents):
        if agent not in actions:
            _raise_bad_keys(actions, agents)
        out[i] = _as_numeric_array(agent, actions[agent])
    values = out.ravel().tolist()
    if not all(-1.0 <= v <= 1.0 for v in values):  # False for NaN too
        for i, agent in enumerate(agents):
            _check_values(agent, values[ACT_DIM * i : ACT_DIM * (i + 1)])
    return out


def validate_action_batch(
    agent: str, actions: Any, num_envs: int, rows: np.ndarray | None = None
) -> np.ndarray:
    """The vectorised :func:`validate_action`: ``actions`` of one agent in ``num_envs`` worlds,
    shape ``(num_envs, 3)``, to a float64 array, or the same typed errors, naming the first bad
    world (``"action of 'chaser_0' in env 3 contains NaN or inf: ..."``).  Values are checked in
    the worlds where ``rows`` (bool ``(num_envs,)``) is True (all when None): the others do not
    step (a vector env's autoreset), so their actions are ignored."""
    if isinstance(actions, np.ndarray):
        arr = actions
    else:
        try:
            arr = np.asarray(actions)
        except (ValueError, TypeError) as exc:  # ragged nested sequences
            raise InvalidActionError(
                f"actions of {agent!r} cannot be read as an array of shape "
                f"({num_envs}, {ACT_DIM}): {exc}"
            ) from None
    if arr.dtype.kind not in "iuf":
        raise ActionTypeError(f"actions of {agent!r} must be real numbers, got dtype {arr.dtype}")
    if arr.shape != (num_envs, ACT_DIM):
        raise InvalidActionError(
            f"actions of {agent!r} must have shape ({num_envs}, {ACT_DIM}) (one [vx, vy, gaze] "
            f"per env), got {arr.shape}"
        )
    a = arr.astype(np.float64)
    if a.size and a.min() >= -1.0 and a.max() <= 1.0:  # min/max are NaN if any value is
        return a
    ok = (a >= -1.0) & (a <= 1.0)  # False for NaN as well
    bad = ~ok.all(axis=1)
    if rows is not None:
        bad &= rows
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        _check_values(agent, a[k].tolist(), f" in env {k}")
    return a


def validate_actions_batch(
    actions: Any,
    num_envs: int,
    rows: np.ndarray | None = None,
    agents: tuple[str, ...] | list[str] = AGENTS,
) -> np.ndarray:
    """The vectorised :func:`validate_actions`: a dict ``{agent: (num_envs, 3) actions}`` with
    exactly ``agents`` to a float64 ``(num_envs, n_agents, 3)`` array, or the same typed
    errors (see :func:`validate_action_batch` for ``rows`` and the messages)."""
    if not isinstance(actions, (dict, Mapping)):
        raise InvalidActionError(
            f"actions must be a dict {{agent: (num_envs, 3) array}}, got {type(actions).__name__}"
        )
    if len(actions) != len(agents) or any(a not in actions for a in agents):
        _raise_bad_keys(actions, agents)
    out = np.empty((num_envs, len(agents), ACT_DIM))
    for i, agent in enumerate(agents):
        out[:, i] = validate_action_batch(agent, actions[agent], num_envs, rows)
    return out


def _raise_bad_keys(actions: Mapping[Any, Any], agents: tuple[str, ...] | list[str]) -> None:
    missing = [a for a in agents if a not in actions]
    unknown = [a for a in actions if a not in agents]
    parts = []
    if missing:
        parts.append(f"missing action for {', '.join(map(repr, missing))}")
    if unknown:
        parts.append(f"unknown agent {', '.join(map(repr, unknown))}")
    raise InvalidActionError(
        f"{'; '.join(parts)} (expected exactly the agents {', '.join(agents)})"
    )
