"""Single-agent Gymnasium views of the two-agent pursuit env, for evaluation loops and RL.

:class:`SingleAgentEnv` plays one role; the other role is played by an *opponent*, any object
with the :class:`~pursuit_env.core.Agent` interface (``reset(seed)``, ``act(obs, info)``).
Registered ids (on ``import pursuit_env``)::

    gymnasium.make("pursuit_env/Chaser-v0")   # you are the chaser, opponent: scripted runner
    gymnasium.make("pursuit_env/Runner-v0")   # you are the runner, opponent: scripted chaser

Any keyword of :class:`~pursuit_env.pursuit_v0.PursuitParallelEnv` can be passed through
``gymnasium.make(id, **kwargs)``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from pursuit_env import core
from pursuit_env.city import City
from pursuit_env.pursuit_v0 import PursuitParallelEnv
from pursuit_env.scripted import GreedyAgent, RandomAgent, normalize_role

__all__ = ["SingleAgentEnv", "resolve_opponent", "register_envs", "ENV_IDS"]

ENV_IDS = {"chaser": "pursuit_env/Chaser-v0", "runner": "pursuit_env/Runner-v0"}


def resolve_opponent(
    opponent: Any,
    role: str,
    city: City,
    speed: float = core.DEFAULT_SPEED,
    max_cycles: int = 28,
    options: Mapping[str, Any] | None = None,
) -> Any:
    """Turn ``opponent`` into an agent object playing ``role``.

    ``None`` or ``"naive"``: the naive planner (``planners.make_agent(role, "naive")``, the
    default); ``"scripted"``: :class:`~pursuit_env.scripted.GreedyAgent`; ``"random"``:
    :class:`~pursuit_env.scripted.RandomAgent`; any other string is a planner level
    (``"smart"``, ``"smartest"``, ``"smarter"``, ``"2"``, ...), created by
    ``planners.make_agent(role, level, city=city, max_cycles=..., speed=..., **options)``
    (imported only then, so the env itself holds no planner code); any other object must have
    callable ``reset`` and ``act``.  ``options`` are planner options such as ``K`` and ``L``.
    """
    role = normalize_role(role)
    if opponent is None:
        opponent = "naive"
    if opponent == "scripted":
        x0, y0, x1, y1 = city.bounds
        return GreedyAgent(role, speed=speed, centre=(0.5 * (x0 + x1), 0.5 * (y0 + y1)))
    if opponent == "random":
        return RandomAgent(core.action_space())
    if isinstance(opponent, str):
        try:
            planners = importlib.import_module("planners")
        except ImportError as exc:
            raise ValueError(
                f"opponent {opponent!r} needs the 'planners' package, which cannot be imported "
                f"({exc}); use 'scripted', 'random' or an agent object"
            ) from exc
        opts = {"max_cycles": max_cycles, "speed": speed, **dict(options or {})}
        return planners.make_agent(role, opponent, city=city, **opts)
    if not (
        callable(getattr(opponent, "reset", None)) and callable(getattr(opponent, "act", None))
    ):
        raise TypeError(
            "opponent must be None, a name ('scripted', 'random' or a planner level) or an "
            f"object with reset(seed) and act(observation, info); got {opponent!r}"
        )
    return opponent


class SingleAgentEnv(gym.Env):  # type: ignore[misc]
    """One role of the pursuit env as a ``gymnasium.Env``; the other role is ``opponent``.

    Parameters
    ----------
    role:
        ``"chaser"`` or ``"runner"``: the role the Gym user controls.
    opponent:
        Who plays the other role (see :func:`resolve_opponent`); default: the naive planner.
        An agent object is used as is (not copied): give every env of a vector env its own.
    opponent_options:
        Planner options for a named opponent, e.g. ``{"K": 16, "L": 4}``.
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
        self.agent = core.CHASER if self.role == "chaser" else core.RUNNER
        self.other = core.RUNNER if self.role == "chaser" else core.CHASER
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
        super().reset(seed=seed)
        env_seed, opponent_seed = (int(s) for s in self.np_random.integers(0, 2**63 - 1, size=2))
        obs, infos = self.parallel_env.reset(seed=env_seed, options=options)
        self.opponent.reset(opponent_seed)
        self.opponent_observation, self.opponent_info = obs[self.other], infos[self.other]
        return obs[self.agent], infos[self.agent]

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.opponent_observation is None or self.opponent_info is None:
            raise core.StepOrderError("step() called before reset(); call reset() first")
        if not self.parallel_env.agents:
            raise core.StepOrderError(
                "step() called after the episode ended (terminated or truncated); call reset()"
            )
        core.validate_action(self.agent, action)  # reject before the opponent acts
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
                kwargs={"role": role},
            )
