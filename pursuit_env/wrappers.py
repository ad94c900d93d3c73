"""Single-agent Gymnasium views of the two-agent pursuit env, for evaluation loops and RL.

:class:`SingleAgentEnv` plays one role; the other role is played by an *opponent*: a name
looked up in :mod:`pursuit_env.opponents` (``"scripted"``, ``"random"``, and whatever
installed packages register, such as the planning agents' levels ``"naive"``, ``"smart"``) or any
object with the :class:`~pursuit_env.agent.Agent` interface (``reset(seed)``, ``act(obs, info)``).
Registered ids (on ``import pursuit_env``)::

    gymnasium.make("pursuit_env/Chaser-v0")                      # opponent: "naive" runner
    gymnasium.make("pursuit_env/Runner-v0", opponent="scripted") # a straight-line chaser

Any keyword of :class:`~pursuit_env.pursuit_v0.PursuitParallelEnv` can be passed through
``gymnasium.make(id, **kwargs)``.  ``gymnasium.make_vec(id, num_envs=N, **kwargs)`` builds the
batched :class:`~pursuit_env.vector.PursuitRoleVectorEnv` (the ids' ``vector_entry_point``,
:func:`~pursuit_env.vector.gym_vector_entry_point`; same defaults as ``gymnasium.make``);
``vectorization_mode="sync"`` or ``"async"`` gives Gymnasium's vector envs over
:class:`SingleAgentEnv`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from pursuit_env.config import CHASER, RUNNER
from pursuit_env.errors import StepOrderError
from pursuit_env.opponents import DEFAULT_OPPONENT, resolve_opponent
from pursuit_env.pursuit_v0 import PursuitParallelEnv
from pursuit_env.scripted import normalize_role
from pursuit_env.validation import check_seed, validate_action

# resolve_opponent and DEFAULT_OPPONENT live in pursuit_env.opponents (so that the vector env
# can use them without importing this module); imported here under their old home's names
__all__ = ["SingleAgentEnv", "resolve_opponent", "register_envs", "ENV_IDS", "DEFAULT_OPPONENT"]

ENV_IDS = {"chaser": "pursuit_env/Chaser-v0", "runner": "pursuit_env/Runner-v0"}


class SingleAgentEnv(gym.Env):  # type: ignore[misc]
    """One role of the pursuit env as a ``gymnasium.Env``; the other role is ``opponent``.

    Parameters
    ----------
    role:
        ``"chaser"`` or ``"runner"``: the role the Gym user controls.
    opponent:
        Who plays the other role (see :func:`resolve_opponent`); default ``"naive"``.
        An agent object is used as is (not copied): give every env of a vector env its own.
    opponent_options:
        Options of a named opponent's factory, e.g. ``{"K": 32, "L": 8}`` for a planner.
    **env_kwargs:
        Options of :class:`~pursuit_env.pursuit_v0.PursuitParallelEnv` (``city``,
        ``max_cycles``, ``render_mode``, ...).

    Spaces, rewards, termination and infos are those of the chosen role in the parallel env.
    Seeding: ``reset(seed)`` seeds this env's ``np_random``; every reset draws from it the seed
    of the parallel env's reset and the opponent's ``reset(seed)``, so a seeded episode (and
    every unseeded one after it) is reproducible, opponent included.  The opponent's
    observation and info are available as :attr:`opponent_observation` / :attr:`opponent_info`.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        role: str = "chaser",
        opponent: Any = None,
        opponent_options: Mapping[str, Any] | None = None,
        **env_kwargs: Any,
    ) -> None:
        self.role = normalize_role(role)
        self.agent = CHASER if self.role == "chaser" else RUNNER
        self.other = RUNNER if self.role == "chaser" else CHASER
        self.parallel_env = PursuitParallelEnv(**env_kwargs)
        self.render_mode = self.parallel_env.render_mode
        other_role = "runner" if self.role == "chaser" else "chaser"
        cfg = self.parallel_env.config
        self.opponent = resolve_opponent(
            opponent,
            other_role,
            self.parallel_env.city,
            cfg.speed,
            cfg.max_cycles,
            opponent_options,
        )
        self.observation_space = self.parallel_env.observation_space(self.agent)
        self.action_space = self.parallel_env.action_space(self.agent)
        self.opponent_observation: np.ndarray | None = None
        self.opponent_info: dict[str, Any] | None = None

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=check_seed(seed))  # typed errors; numpy integers accepted
        env_seed, opponent_seed = (int(s) for s in self.np_random.integers(0, 2**63 - 1, size=2))
        obs, infos = self.parallel_env.reset(seed=env_seed, options=options)
        self.opponent.reset(opponent_seed)
        self.opponent_observation, self.opponent_info = obs[self.other], infos[self.other]
        return obs[self.agent], infos[self.agent]

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.opponent_observation is None or self.opponent_info is None:
            raise StepOrderError("step() called before reset(); call reset() first")
        if not self.parallel_env.agents:
            raise StepOrderError(
                "step() called after the episode ended (terminated or truncated); call reset()"
            )
        validate_action(self.agent, action)  # reject before the opponent acts
        other_action = self.opponent.act(self.opponent_observation, self.opponent_info)
        obs, rew, term, trunc, infos = self.parallel_env.step(
            {self.agent: action, self.other: other_action}
        )
        self.opponent_observation, self.opponent_info = obs[self.other], infos[self.other]
        return (
            obs[self.agent],
            rew[self.agent],
            term[self.agent],
            trunc[self.agent],
            infos[self.agent],
        )

    def render(self) -> np.ndarray | None:
        return self.parallel_env.render()

    def close(self) -> None:
        self.parallel_env.close()

    def set_overlay(self, key: str, overlay: Any) -> None:
        """Forward to the parallel env's :meth:`~PursuitParallelEnv.set_overlay`."""
        self.parallel_env.set_overlay(key, overlay)


def register_envs() -> None:
    """Register the Gym ids (idempotent; called on ``import pursuit_env``)."""
    for role, env_id in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="pursuit_env.wrappers:SingleAgentEnv",
                # gymnasium.make_vec(env_id, num_envs=N): the batched PursuitRoleVectorEnv
                vector_entry_point="pursuit_env.vector:gym_vector_entry_point",
                kwargs={"role": role},
            )
