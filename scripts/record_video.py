#!/usr/bin/env python
"""Record one episode of any pairing to an mp4 or a GIF, with the planners' beliefs drawn.

Each side is a planner level (chaser: naive, smart, smartest; runner: naive, smarter, smartest; or an int
level), ``scripted``, ``random`` or a saved SB3 model ``ppo:PATH.zip`` (``ppo-sample:PATH.zip``:
its sampled actions); the planners' options (``-K``, ``-L``, ``--runner-candidates``, ...) have
every script's defaults.  The format follows the
extension of ``--out``: ``.gif`` (pillow, always available with the ``plot`` extra) or ``.mp4``
(needs ``imageio-ffmpeg``: ``pip install imageio-ffmpeg``).

Frames are those of :mod:`planners.experiments.episodes` (as in ``scripts/play.py``): frame 0
shows the start, frame ``t + 1`` the state after step ``t`` with, for a planner, the belief
behind its decision at ``t`` (``agent.overlays()``), and a legend naming what is drawn.

Seeds: ``--seed S`` plays the episode that ``pursuit_env.evaluation.run_episode(env, chaser,
runner, S)`` plays (same env, chaser and runner seeds).

Examples::

    python scripts/record_video.py --chaser smart --runner naive --seed 3 --out smart.gif
    python scripts/record_video.py --chaser ppo:runs/ppo-chaser/model.zip --runner smarter \\
        -T 28 --fps 4 --out learned.mp4
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from planners.experiments.cli import (
    add_agent_flags,
    add_debug_flag,
    add_deprecated_alias,
    check_counts,
    checked,
    fail,
    planner_options,
    run_cli,
)
from planners.experiments.episodes import check_video_path, record_episode, write_video
from planners.experiments.options import AgentSpec
from pursuit_env.config import DEFAULT_FOV_DEG, DEFAULT_MAX_CYCLES

KINDS = ("planner", "named", "ppo", "ppo-sample")


def build_agent(spec: AgentSpec, args: argparse.Namespace) -> Any:
    """The agent of a parsed spec, with the run's planner options, horizon and cone."""
    from planners.experiments.options import build_agent as build

    options = {**args.planner.agent_kwargs(), "max_cycles": args.T, "fov_deg": args.fov}
    return build(spec, args.city, options, max_cycles=args.T)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--chaser",
        default="smart",
        help="chaser: naive|smart|smartest|<int>|scripted|random|ppo:PATH.zip (default: smart)",
    )
    p.add_argument(
        "--runner",
        default="naive",
        help="runner: naive|smarter|smartest|<int>|scripted|random|ppo:PATH.zip (default: naive)",
    )
    p.add_argument("--out", type=Path, required=True, help="video file, .gif or .mp4")
    p.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    p.add_argument("--fps", type=float, default=4.0, help="frames per second (default 4)")
    p.add_argument(
        "-T",
        type=int,
        default=DEFAULT_MAX_CYCLES,
        help="episode length (default %(default)s, paper)",
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument(
        "--fov",
        type=float,
        default=DEFAULT_FOV_DEG,
        help="view cone in degrees (default %(default)s)",
    )
    p.add_argument("--size", type=int, default=512, help="frame size in pixels (default 512)")
    p.add_argument("--chaser-start", default=None, help="landmark the chaser starts at")
    p.add_argument("--runner-start", default=None, help="landmark the runner starts at")
    p.add_argument("--runner-goal", default=None, help="landmark the runner heads for")
    p.add_argument("--no-overlay", action="store_true", help="do not draw the planners' beliefs")
    add_agent_flags(p)
    add_deprecated_alias(p, "--n-candidates", "--runner-candidates", "runner_candidates", int)
    add_debug_flag(p)
    args = p.parse_args(argv)
    args.planner = checked(p, args, lambda: planner_options(args))
    check_counts(p, args, "T", "size")
    if not args.fps > 0:
        fail(p, f"--fps must be > 0, got {args.fps}")
    checked(p, args, lambda: check_video_path(args.out))  # fail before playing a long episode
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from pursuit_env import pursuit_v0

    env = pursuit_v0.parallel_env(
        render_mode="rgb_array",
        render_size=args.size,
        city=args.city,
        max_cycles=args.T,
        fov_deg=args.fov,
    )
    chaser = build_agent(AgentSpec.parse("chaser", args.chaser, KINDS), args)
    runner = build_agent(AgentSpec.parse("runner", args.runner, KINDS), args)
    names = {
        "chaser_start": args.chaser_start,
        "runner_start": args.runner_start,
        "runner_goal": args.runner_goal,
    }
    options = {k: v for k, v in names.items() if v is not None} or None
    result, rec = record_episode(
        env, chaser, runner, args.seed, options, overlays=not args.no_overlay
    )
    for agent in (chaser, runner):
        if callable(getattr(agent, "close", None)):
            agent.close()
    env.close()
    write_video(args.out, rec.frames, args.fps)
    info = {
        "detected": result.detected,
        "detection_step": result.detection_step,
        "steps": result.steps,
    }
    print(json.dumps({"video": str(args.out), "frames": len(rec.frames), **info}))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
