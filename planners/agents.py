"""Planning-as-inference agents that play ``pursuit_v0`` through its API: observation in,
action out.

``make_agent(role, level)`` builds every agent of the paper from one recursive model
(:mod:`planners.models`):

=========  =====  ===========  ==========================================================
role       level  paper name   decision
=========  =====  ===========  ==========================================================
chaser     0      naive        goal ~ Uniform(landmarks), follow one RRT path, new goal on
                               arrival; gaze along motion
chaser     k>=1   smart (1),   one SMC step of the inference core over its own moves: ``K``
                  smartest (2) plans from its true position, each weighted by ``L``
                               level-(k-1) runner samples; the move is the next position of
                               the first resampled plan; gaze at the belief (weighted runner
                               samples)
runner     0      naive        one RRT path from its position to its goal, followed
runner     k>=1   smarter (1)  ``n_candidates`` RRT paths to its goal, each weighted by its
                               risk: the log-mean-exp of ``exp(-alpha T_vis) w~`` over ``M``
                               imagined level-(k-1) chasers from the chaser's last observed
                               position; follows one drawn by weight (an SMC step with n = 1)
=========  =====  ===========  ==========================================================

An agent keeps its clock and its beliefs from the observations it is given: ``act`` called
twice on the same observation returns the same action without drawing again.  Every random
draw comes from the agent's own ``numpy.random.Generator`` (seeded by ``reset(seed=...)``);
with ``workers > 1`` the chaser's particles are evaluated in a process pool in a fixed number
of chunks with deterministically spawned child seeds, so the episode is the same, bit for
bit, for any number of workers.

Each level >= 1 decision is kept as a typed :class:`Decision` (``agent.decision``: the core's
:class:`~planners.inference.SMCStep`, log Z and ESS per level); callers read its fields, and
:meth:`PlannerAgent.overlays` draws it.

Re-planning.  The acting runner plans once by default (``replan_every=None``), as the paper's
code does and as the chaser's model of it assumes (a level-(k-1) runner sample is one
whole-episode path): a re-planning runner is a different agent from the one the chaser reasons
about.  ``replan_every=n`` re-plans every ``n`` steps, each time over ``M`` fresh imagined
chasers from the chaser's observed past; whether that pays is for the science run to choose.

The agent is built from parts (:mod:`planners.agent`): a shell that checks the observations
and keeps the memory, one decision part per role and level family, the chaser's particle
evaluator (the process pool) and the render overlays; this module is their public face.

Configs compose: :class:`AgentConfig` holds the env's config (horizon and speed, never copied),
a :class:`~planners.models.ModelConfig` and an RRT config; :func:`make_agent` maps the flat
keyword options (:data:`AGENT_OPTIONS`) onto it.  Bad input raises the typed errors of
:mod:`planners.errors`.
"""

from __future__ import annotations

from typing import Any

from planners.agent.chaser import belief_gaze
from planners.agent.config import (
    AGENT_OPTIONS,
    LEVEL_NAMES,
    AgentConfig,
    Role,
    agent_config,
    agent_options,
    parse_level,
)
from planners.agent.decision import Decision
from planners.agent.paths import ensure_path_bank_file, get_path_bank, make_path_sampler
from planners.agent.shell import PlannerAgent
from pursuit_env.city import City, load_city

__all__ = [
    "AGENT_OPTIONS",
    "AgentConfig",
    "Decision",
    "PlannerAgent",
    "Role",
    "agent_config",
    "agent_options",
    "belief_gaze",
    "ensure_path_bank_file",
    "get_path_bank",
    "make_agent",
    "make_path_sampler",
    "LEVEL_NAMES",
    "parse_level",
]


def make_agent(
    role: Role, level: int | str, city: str | City | None = None, **options: Any
) -> PlannerAgent:
    """Build a planner agent: ``make_agent("chaser", "smart", K=128, L=16)``.

    ``role`` is ``"chaser"`` or ``"runner"``; ``level`` an int ``>= 0`` or a name (chaser:
    naive/smart/smartest, runner: naive/smarter/smartest); ``city`` the map the agent knows
    (default: the env's city, else ``"bremen"``).  The options are those of
    :data:`AGENT_OPTIONS`, flat (``K=..., alpha=..., max_cycles=...``) or composed
    (``model=ModelConfig(...), rrt=RRTConfig(...)``); ``env=`` an :class:`EnvConfig` or an env
    gives the horizon and the speed (without it they are the env's defaults, or the flat
    ``max_cycles``/``speed``).

    Raises
    ------
    UnknownOptionError
        An unknown option name (a ``TypeError``; the message lists the known options).
    AgentConfigError
        A bad role, level or option value (a ``ValueError``).
    EnvMismatchError
        ``max_cycles``/``speed`` contradicting ``env``.
    """
    lvl = parse_level(role, level)
    config = agent_config(city, **options)
    if city is None or "env" not in options:  # the env's city (built from ``city`` if given)
        agent_city = config.env.resolved_city
    else:  # the agent knows its own map, the env gives the game's constants
        agent_city = load_city(city)
    return PlannerAgent(role, lvl, agent_city, config)
