#!/usr/bin/env python
"""Play one episode of ``pursuit_v0``: any chaser level against any runner level, optionally
recorded as an animated GIF with the chaser's isovist and beliefs.

Levels are ints or names: chaser ``naive`` (0), ``smart`` (1), ``smartest`` (2); runner
``naive`` (0), ``smarter`` (1).  The episode ends at the first detection or after T steps.

GIF (``--gif PATH``): one frame per step from the env's ``rgb_array`` renderer (a legend,
placed clear of the landmarks, names what each frame draws): buildings, landmarks, both agents
(the chaser's tip points along its gaze, the runner's tick along its heading) with their
trails, the chaser's view cone (yellow), the runner's goal (red ring) and, after each decision,
the chaser's beliefs from ``agent.overlays()``: believed runner positions (magenta dots),
imagined runner paths (pink) and its resampled plans (green).  ``--show-runner`` adds a smarter
runner's imagined chasers.  The overlays in a frame at step t+1 are those of the decision
taken at step t (:mod:`planners.experiments.episodes`).

Output: the outcome (detected or not, at which step), the timing line and a one-line JSON
summary as the last line of stdout.  The timing line splits the episode's time into parts
that add up to it (:class:`planners.experiments.episodes.EpisodeTiming`): the chaser's and
the runner's decisions (with ``--workers`` > 1 the pool's time, its compiling included), the
rendering, numba compiling kernels in this process (first runs only) and the rest (the env's
reset and steps); the GIF's writing and building the agents come after it.

Example (the README's first command; well under a minute on 2 cores)::

    python scripts/play.py --chaser smart --runner naive -K 32 -L 8 --gif out/demo.gif
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from planners.experiments.cli import (
    ScriptError,
    add_agent_flags,
    add_debug_flag,
    check_counts,
    checked,
    fail,
    planner_options,
    run_cli,
)
from planners.experiments.episodes import (
    CompileClock,
    TimedAgent,
    check_video_path,
    episode_timing,
    outcome_text,
    record_episode,
    write_video,
)
from pursuit_env.config import DEFAULT_MAX_CYCLES


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--chaser",
        default="smart",
        help="chaser level: int or naive/smart/smartest (default smart)",
    )
    p.add_argument(
        "--runner",
        default="naive",
        help="runner level: int or naive/smarter/smartest (default naive)",
    )
    p.add_argument(
        "-T",
        type=int,
        default=DEFAULT_MAX_CYCLES,
        help="episode length in steps (default %(default)s)",
    )
    p.add_argument(
        "--gaze",
        choices=["belief", "oracle"],
        default="belief",
        help="chaser's gaze: 'belief' (the paper: toward its believed runner positions) or "
        "'oracle' (the original code: at the runner's true position within 0.4, else along "
        "its motion; env chaser_gaze='oracle')",
    )
    p.add_argument("--chaser-start", default=None, help="chaser's start landmark (default: drawn)")
    p.add_argument("--runner-start", default=None, help="runner's start landmark (default: drawn)")
    p.add_argument("--runner-goal", default=None, help="runner's goal landmark (default: drawn)")
    p.add_argument(
        "--known-runner-start",
        action="store_true",
        help="tell the chaser's model the runner's start (needs --runner-start; the paper's "
        "original scenario)",
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--seed", type=int, default=0, help="episode seed (env, chaser and runner)")
    p.add_argument(
        "--workers", type=int, default=1, help="processes for the chaser's particles (default 1)"
    )
    p.add_argument("--gif", type=Path, default=None, help="write an animated GIF of the episode")
    p.add_argument("--fps", type=float, default=4.0, help="GIF frames per second (default 4)")
    p.add_argument("--size", type=int, default=512, help="GIF frame size in pixels (default 512)")
    p.add_argument(
        "--show-runner",
        action="store_true",
        help="also draw a smarter runner's imagined chaser paths",
    )
    add_agent_flags(p)
    add_debug_flag(p)
    args = p.parse_args(argv)
    if args.known_runner_start and args.runner_start is None:
        fail(p, "--known-runner-start needs --runner-start")
    args.planner = checked(p, args, lambda: planner_options(args))
    check_counts(p, args, "T", "workers")
    if not args.fps > 0:
        fail(p, f"--fps must be > 0, got {args.fps}")
    if args.gif is not None:
        checked(p, args, lambda: check_video_path(args.gif))  # before an episode is played
    return args


def _nearest_landmark(city: Any, p: np.ndarray) -> str:
    d = np.hypot(*(city.landmark_xy - np.asarray(p)).T)
    return str(city.landmark_names[int(np.argmin(d))])


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from planners.experiments.options import AgentSpec, build_agent
    from pursuit_env import pursuit_v0

    try:
        c_spec = AgentSpec.parse("chaser", args.chaser, kinds=("planner",))
        r_spec = AgentSpec.parse("runner", args.runner, kinds=("planner",))
    except ValueError as exc:
        raise ScriptError(str(exc)) from None
    c_name, r_name = c_spec.name, r_spec.name
    env = pursuit_v0.parallel_env(
        city=args.city,
        max_cycles=args.T,
        chaser_gaze="oracle" if args.gaze == "oracle" else "action",
        render_mode="rgb_array" if args.gif else None,
        render_size=args.size,
    )
    t_build = time.perf_counter()
    chaser_opts: dict[str, Any] = {**args.planner.chaser_kwargs(), "max_cycles": args.T}
    chaser_opts["workers"] = args.workers
    if args.known_runner_start:
        chaser_opts["runner_start"] = args.runner_start
    chaser = build_agent(c_spec, env.city, chaser_opts)
    runner = build_agent(r_spec, env.city, {**args.planner.runner_kwargs(), "max_cycles": args.T})
    t_build = time.perf_counter() - t_build
    options = {
        k: v
        for k, v in (
            ("chaser_start", args.chaser_start),
            ("runner_start", args.runner_start),
            ("runner_goal", args.runner_goal),
        )
        if v is not None
    }
    for key, name in options.items():
        if name not in env.city.landmark_names:
            raise ScriptError(
                f"--{key.replace('_', '-')} {name!r} is not a landmark of {env.city.name}; "
                f"landmarks: {', '.join(env.city.landmark_names)}"
            )
    clock = CompileClock()
    timed_c, timed_r = TimedAgent(chaser, clock), TimedAgent(runner, clock)
    from tqdm import tqdm

    bar = tqdm(total=args.T, desc=f"{c_name} chaser vs {r_name} runner", dynamic_ncols=True)
    drawn = {"chaser": chaser, **({"runner": runner} if args.show_runner else {})}
    with clock:
        res, rec = record_episode(
            env,
            timed_c,
            timed_r,
            args.seed,
            options or None,
            overlays=drawn,
            render=args.gif is not None,
            on_frame=lambda i: bar.update(1) if i > 0 else None,
            clock=clock,
        )
    bar.close()
    timing = episode_timing(res, timed_c, timed_r, rec, clock)
    chaser.close()
    runner.close()
    env.close()
    frames = rec.frames

    gif_s = 0.0
    if args.gif:
        t0 = time.perf_counter()
        write_video(args.gif, frames, args.fps, hold_s=1.5)  # the last frame stays 1.5 s
        gif_s = time.perf_counter() - t0

    city = env.unwrapped.city
    outcome = outcome_text(res)
    print(
        f"{c_name} chaser vs {r_name} runner (K={args.K}, L={args.L}, gaze={args.gaze}): {outcome}"
    )
    print(
        timing.line()
        + (f"; GIF {gif_s:.1f} s -> {args.gif}" if args.gif else "")
        + f"; agents built in {t_build:.1f} s"
    )
    summary = {
        "chaser": c_name,
        "runner": r_name,
        "K": args.K,
        "L": args.L,
        "T": args.T,
        "seed": args.seed,
        "gaze": args.gaze,
        "chaser_start": _nearest_landmark(city, res.chaser.positions[0]),
        "runner_start": _nearest_landmark(city, res.runner.positions[0]),
        "runner_goal": env.unwrapped.world.goal_name,
        "detected": res.detected,
        "detection_step": res.detection_step,
        "steps": res.steps,
        "runtime_s": round(timing.total_s, 3),
        **{f"{k}_s": round(v, 3) for k, v in timing.parts().items()},
        "gif": str(args.gif) if args.gif else None,
        "frames": len(frames),
    }
    print(json.dumps(summary))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
