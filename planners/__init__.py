"""Planners for the pursuit env: RRT path sampling (:mod:`planners.rrt`), a log-space
importance sampling / SMC core (:mod:`planners.inference`), the nested chaser-runner models
(:mod:`planners.models`) and the agents that play the env (:mod:`planners.agents`).

``make_agent(role, level, city="bremen", **options)`` is the entry point.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__all__ = ["make_agent", "AgentConfig", "PlannerAgent"]

if TYPE_CHECKING:
    from planners.agents import AgentConfig, PlannerAgent, make_agent


def __getattr__(name: str) -> Any:
    # imported lazily: `import planners.inference` should not load OMPL
    if name in __all__:
        from planners import agents

        return getattr(agents, name)
    raise AttributeError(f"module 'planners' has no attribute {name!r}")
