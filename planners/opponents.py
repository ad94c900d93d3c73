"""The planner levels as named opponents of the env's Gym ids.

``pyproject.toml`` declares ``register`` in the entry-point group ``pursuit_env.opponents``, so
``gymnasium.make("pursuit_env/Chaser-v0", opponent="smart")`` finds these names once the
project is installed; the env itself never imports this package.

A named planner opponent plays inside an RL loop, one decision per env step, so it gets
:data:`RL_BUDGET` (small ``K``, ``L`` and ``n_candidates``) unless ``opponent_options``
override it; its cost per step is in the README.
"""

from __future__ import annotations

from typing import Any

from planners.agents import LEVEL_NAMES, make_agent

__all__ = ["RL_BUDGET", "OPPONENT_NAMES", "register", "planner_opponent"]

RL_BUDGET: dict[str, int] = {"K": 16, "L": 4, "n_candidates": 16}
"""Default planner budget of a named opponent: chaser particles ``K``, runner samples per
particle ``L``, candidate paths of a level >= 1 runner ``n_candidates``."""

OPPONENT_NAMES: tuple[str, ...] = tuple(dict.fromkeys(n for d in LEVEL_NAMES.values() for n in d))


def planner_opponent(level: str) -> Any:
    """The factory ``(role, *, city, speed, max_cycles, **options) -> PlannerAgent`` of one
    planner level name."""

    def factory(role: Any, *, city: Any, speed: float, max_cycles: int, **options: Any) -> Any:
        opts = {**RL_BUDGET, **options}
        return make_agent(role, level, city=city, speed=speed, max_cycles=max_cycles, **opts)

    factory.__name__ = f"planner_{level}"
    factory.__qualname__ = factory.__name__
    return factory


def register(registry: Any) -> None:
    """Register every planner level name (``naive``, ``smart``, ``smartest``, ``smarter``)
    in the env's opponent registry (the entry point of ``pursuit_env.opponents``)."""
    for name in OPPONENT_NAMES:
        registry.register(name, planner_opponent(name), replace=True)
