"""The interface of every policy that plays the pursuit env: :class:`Agent`."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Agent"]


@runtime_checkable
class Agent(Protocol):
    """The interface of every policy (scripted agents, planning agents, Gym-wrapper opponents).

    ``reset(seed)`` starts a new episode (all randomness of the agent must come from a
    Generator seeded by ``seed``); ``act(observation, info)`` gets the agent's own observation
    (``float32 (14,)``) and info dict and returns an action ``(3,)`` in ``[-1, 1]``.

    Optional: an attribute ``parallel_safe`` that is True says that ``act`` shares no mutable
    state with other agents, so the batched role env may call the agents of its worlds from
    several threads at once (:class:`~pursuit_env.vector.PursuitRoleVectorEnv`); without it
    they act one by one.
    """

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray: ...
