#!/usr/bin/env python
"""One episode of two scripted agents (greedy chaser vs greedy runner) in pursuit_v0.

    python scripts/demo_scripted.py                       # prints the outcome
    python scripts/demo_scripted.py --seed 3 --gif out/demo.gif

The chaser heads for the map centre and sweeps its gaze there; the runner walks straight to its
goal.  Both are :class:`pursuit_env.GreedyAgent` (no path planning).  The episode is
``pursuit_env.evaluation.run_episode(env, chaser, runner, seed)``, recorded by
:mod:`planners.experiments.episodes`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from planners.experiments.cli import add_debug_flag, run_cli
from planners.experiments.episodes import check_video_path, record_episode, write_video
from pursuit_env.config import DEFAULT_MAX_CYCLES


def run_episode(
    seed: int = 0,
    city: str = "bremen",
    gif: str | Path | None = None,
    max_cycles: int = DEFAULT_MAX_CYCLES,
) -> dict[str, Any]:
    """Play one episode; return its outcome; write an animated GIF to ``gif`` if given."""
    from pursuit_env import pursuit_v0
    from pursuit_env.opponents import make_opponent

    env = pursuit_v0.parallel_env(
        city=city, max_cycles=max_cycles, render_mode="rgb_array" if gif else None
    )
    kw = {"city": env.city, "speed": env.config.speed, "max_cycles": max_cycles}
    chaser = make_opponent("scripted", "chaser", **kw)
    runner = make_opponent("scripted", "runner", **kw)
    result, rec = record_episode(env, chaser, runner, seed, render=gif is not None)
    world = env.world
    outcome: dict[str, Any] = {
        "seed": seed,
        "city": env.city.name,
        "runner_goal": world.goal_name,
        "steps": result.steps,
        "detected": result.detected,
        "runner_at_goal": world.at_goal,
        "returns": result.rewards,
        "result": (
            f"chaser detected the runner at step {result.detection_step}"
            if result.detected
            else f"runner evaded for {result.steps} steps"
            + (" and reached its goal" if world.at_goal else "")
        ),
    }
    if gif:
        write_video(gif, rec.frames, env.metadata["render_fps"])
        outcome["gif"] = str(gif)
    env.close()
    return outcome


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="One episode of two scripted agents.")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--city", default="bremen", help="bundled name or GeoJSON path")
    parser.add_argument("--max-cycles", type=int, default=DEFAULT_MAX_CYCLES)
    parser.add_argument("--gif", default=None, help="write an animated GIF of the episode here")
    add_debug_flag(parser)
    args = parser.parse_args(argv)
    if args.gif is not None:
        try:
            check_video_path(args.gif)
        except ValueError as exc:
            parser.error(str(exc))
    out = run_episode(args.seed, args.city, args.gif, args.max_cycles)
    print(
        f"seed {out['seed']} on {out['city']}: {out['result']} "
        f"(runner goal {out['runner_goal']}; returns chaser {out['returns']['chaser_0']:+.0f}, "
        f"runner {out['returns']['runner_0']:+.0f})"
    )
    if "gif" in out:
        print(f"wrote {out['gif']}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
