"""The parts of the planner agent (:func:`planners.agents.make_agent` builds it; import from
:mod:`planners.agents`):

* :mod:`~planners.agent.config`: the role and level names, :class:`AgentConfig` and the flat
  options;
* :mod:`~planners.agent.paths`: the path sampler and the landmark path banks;
* :mod:`~planners.agent.shell`: :class:`~planners.agent.shell.PlannerAgent`, the observation checks and the memory
  (:mod:`~planners.agent.memory`), delegating each decision;
* the decision parts, one per role and level family, each returning the typed
  :class:`~planners.agent.decision.Decision`: :mod:`~planners.agent.naive` (level 0),
  :mod:`~planners.agent.chaser` and :mod:`~planners.agent.runner` (level >= 1);
* :mod:`~planners.agent.evaluator`: the chaser's particles in this process or a process pool;
* :mod:`~planners.agent.overlays`: render overlays drawn from a ``Decision``.
"""
