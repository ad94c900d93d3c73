"""Planners for the pursuit env: RRT path sampling (:mod:`planners.rrt`), a log-space
importance sampling / SMC core (:mod:`planners.inference`), the nested chaser-runner models
(:mod:`planners.models`, samplers of that core), the agents that play the env
(:mod:`planners.agents`) and their typed errors (:mod:`planners.errors`).

``make_agent(role, level, city=None, env=None, **options)`` is the entry point.
"""

from __future__ import annotations

from pathlib import Path as _Path
from typing import TYPE_CHECKING, Any

import pursuit_env as _pursuit_env
from pursuit_env.kernel_cache import use_kernel_cache as _use_kernel_cache

# the path kernels (planners/paths/) call the world's compiled geometry: key their cache by the
# sources of both packages and of that subpackage (a folder's own *.py files are hashed)
_use_kernel_cache(
    _Path(_pursuit_env.__file__).parent, _Path(__file__).parent, _Path(__file__).parent / "paths"
)

from planners.errors import (
    AgentConfigError,
    EnvMismatchError,
    ObservationError,
    PlannerError,
    UnknownOptionError,
)

_AGENT_NAMES = ("make_agent", "AgentConfig", "PlannerAgent", "Decision")

__all__ = [
    "make_agent",
    "AgentConfig",
    "PlannerAgent",
    "Decision",
    "PlannerError",
    "AgentConfigError",
    "UnknownOptionError",
    "ObservationError",
    "EnvMismatchError",
]

if TYPE_CHECKING:
    from planners.agents import AgentConfig, Decision, PlannerAgent, make_agent


def __getattr__(name: str) -> Any:
    # imported lazily: `import planners.inference` should not load OMPL
    if name in _AGENT_NAMES:
        from planners import agents

        return getattr(agents, name)
    raise AttributeError(f"module 'planners' has no attribute {name!r}")
