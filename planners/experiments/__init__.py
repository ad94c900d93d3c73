"""Experiments as library code; the scripts in ``scripts/`` are argparse plus calls into it.

* :mod:`~planners.experiments.stats`: Wilson intervals, exact McNemar tests, t-intervals of
  trends;
* :mod:`~planners.experiments.storage`: atomic files, the resumable :class:`JsonlLog`, the run
  folder's ``config.json``;
* :mod:`~planners.experiments.parallel`: unit seeds and the in-process / process-pool / Ray
  backends;
* :mod:`~planners.experiments.episodes`: one recorded episode (frames with the agents'
  overlays and legend) for ``play.py``, ``record_video.py`` and ``demo_scripted.py``;
* :mod:`~planners.experiments.tournament`, :mod:`~planners.experiments.budget_sweep`,
  :mod:`~planners.experiments.heatmaps`: the paper's Table 1, Figs. 4-5 and Fig. 2;
* :mod:`~planners.experiments.training`: PPO against a fixed opponent (the ``rl`` extra);
* :mod:`~planners.experiments.options`: the agent specs (``AgentSpec``) and the planner options
  every experiment shares (``PlannerOptions``);
* :mod:`~planners.experiments.benchmarks`: the speed targets (``TARGETS``), env, mpe2, planner
  and Gym-opponent timings; :mod:`~planners.experiments.rrt_benchmark`: the RRT sampler's;
* :mod:`~planners.experiments.cli`: one-line errors, ``--debug`` and the agent flags for every
  script.
"""

from planners.experiments.parallel import progress, run_units, unit_seed
from planners.experiments.stats import mcnemar_exact, t_quantile_975, trend, wilson_interval
from planners.experiments.storage import (
    JsonlLog,
    atomic_write_json,
    atomic_write_text,
    save_npz_atomic,
)

__all__ = [
    "JsonlLog",
    "atomic_write_json",
    "atomic_write_text",
    "save_npz_atomic",
    "mcnemar_exact",
    "progress",
    "run_units",
    "t_quantile_975",
    "trend",
    "unit_seed",
    "wilson_interval",
]
