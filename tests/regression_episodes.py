"""Recorded episodes that pin the planners' behaviour across refactors (issue 13).

``record(agent_options)`` plays a few short episodes with fixed seeds and fixed options, and
returns every position, gaze, detection flag and the chaser's log Z per step.  The recorded data
were played with the OMPL RRT backend, so the test calls ``record({"rrt_backend": "ompl"})``
(``record()`` alone uses the agents' default, the compiled backend, whose random numbers
differ).  ``python tests/regression_episodes.py`` rewrites ``tests/data/recorded_episodes.json``
with the OMPL backend; only do that for an intended change of behaviour, and say so in the
commit.
"""

from __future__ import annotations

import json
import pathlib
from typing import Any

DATA = pathlib.Path(__file__).parent / "data" / "recorded_episodes.json"

# (chaser level, chaser options, runner level, runner options, episode seed)
CASES: list[tuple[str, dict[str, Any], str, dict[str, Any], int]] = [
    ("smart", {"K": 8, "L": 4}, "naive", {}, 11),
    ("smartest", {"K": 4, "L": 2}, "smarter", {"n_candidates": 8}, 22),
    ("naive", {}, "smarter", {"n_candidates": 8, "replan_every": 3}, 13),
    ("smart", {"K": 6, "L": 3, "gaze": "motion"}, "smarter", {"n_candidates": 6}, 14),
]
MAX_CYCLES = 10


def record(agent_options: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Play every case; ``agent_options`` are added to both agents' options (e.g. the
    backend)."""
    from planners import make_agent
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import run_episode

    extra = dict(agent_options or {})
    out = []
    for c_level, c_opts, r_level, r_opts, seed in CASES:
        env = pursuit_v0.parallel_env(max_cycles=MAX_CYCLES)
        chaser = make_agent("chaser", c_level, max_cycles=MAX_CYCLES, **c_opts, **extra)
        runner = make_agent("runner", r_level, max_cycles=MAX_CYCLES, **r_opts, **extra)
        log_z: list[Any] = []

        def on_step(
            env: Any, obs: Any, infos: Any, chaser: Any = chaser, log_z: Any = log_z
        ) -> None:
            d = chaser.decision  # the chaser's own level: log_z[0]
            log_z.append(d.log_z[0] if d is not None else None)

        res = run_episode(env, chaser, runner, seed, on_step=on_step)
        out.append(
            {
                "case": [c_level, c_opts, r_level, r_opts, seed],
                "detected": res.detected,
                "detection_step": res.detection_step,
                "chaser": res.chaser.positions.tolist(),
                "runner": res.runner.positions.tolist(),
                "chaser_gaze": res.chaser.gazes.tolist(),
                "chaser_log_z": log_z,
            }
        )
        env.close()
    return out


if __name__ == "__main__":
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(record({"rrt_backend": "ompl"}), indent=1) + "\n")
    print(f"wrote {DATA}")
