#!/usr/bin/env python
"""Play one episode of ``pursuit_v0``: any chaser level against any runner level, optionally
recorded as an animated GIF with the chaser's isovist and beliefs.

Levels are ints or names: chaser ``naive`` (0), ``smart`` (1), ``smartest`` (2); runner
``naive`` (0), ``smarter`` (1).  The episode ends at the first detection or after T steps.

GIF (``--gif PATH``): one frame per step from the env's ``rgb_array`` renderer: buildings,
landmarks, both agents with their trails, the chaser's view cone (yellow isovist), the runner's
goal (red ring) and, after each decision, the chaser's beliefs drawn through
``env.unwrapped.set_overlay`` from ``agent.overlays()``: believed runner positions (magenta
dots), imagined runner paths (pink) and its resampled plans (blue).  ``--show-runner`` adds
a smarter runner's imagined chasers.  The overlays in a frame at step t+1 are those of the
decision taken at step t.

Output: the outcome (detected or not, at which step, run times) on stderr-friendly lines and a
one-line JSON summary as the last line of stdout.

Example (the README's first command; well under a minute on 2 cores)::

    python scripts/play.py --chaser smart --runner naive -K 32 -L 8 --gif demo.gif
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np


class Timed:
    """A policy wrapper that adds up the time spent in ``act``."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.seconds = 0.0
        self.calls = 0

    def reset(self, seed: Any = None) -> None:
        self.policy.reset(seed=seed)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        t0 = time.perf_counter()
        a = self.policy.act(observation, info)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return a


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
        "--runner", default="naive", help="runner level: int or naive/smarter (default naive)"
    )
    p.add_argument("-K", type=int, default=32, help="chaser particles (level >= 1; default 32)")
    p.add_argument("-L", type=int, default=8, help="runner samples per particle (default 8)")
    p.add_argument("-T", type=int, default=28, help="episode length in steps (default 28)")
    p.add_argument(
        "--runner-candidates",
        type=int,
        default=64,
        help="paths a smarter runner weighs when it plans (default 64)",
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
    p.add_argument(
        "--rrt-backend", choices=("compiled", "ompl"), default="compiled",
        help="RRT path sampler: compiled kernel (default) or OMPL's RRT (the reference)",
    )  # fmt: skip
    args = p.parse_args(argv)
    if args.known_runner_start and args.runner_start is None:
        p.error("--known-runner-start needs --runner-start")
    if min(args.K, args.L, args.T, args.runner_candidates, args.workers) < 1:
        p.error("-K, -L, -T, --runner-candidates and --workers must be >= 1")
    if args.fps <= 0:
        p.error("--fps must be > 0")
    return args


def _nearest_landmark(city: Any, p: np.ndarray) -> str:
    d = np.hypot(*(city.landmark_xy - np.asarray(p)).T)
    return str(city.landmark_names[int(np.argmin(d))])


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from planners import make_agent
    from planners.agents import LEVEL_NAMES, parse_level
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import run_episode

    c_level = parse_level("chaser", args.chaser)
    r_level = parse_level("runner", args.runner)
    names = {role: {v: k for k, v in LEVEL_NAMES[role].items()} for role in LEVEL_NAMES}
    c_name = names["chaser"].get(c_level, f"level-{c_level}")
    r_name = names["runner"].get(r_level, f"level-{r_level}")
    env = pursuit_v0.parallel_env(
        city=args.city,
        max_cycles=args.T,
        chaser_gaze="oracle" if args.gaze == "oracle" else "action",
        render_mode="rgb_array" if args.gif else None,
        render_size=args.size,
    )
    t_build = time.perf_counter()
    chaser_opts: dict[str, Any] = {"K": args.K, "L": args.L, "max_cycles": args.T}
    chaser_opts["rrt_backend"] = args.rrt_backend
    chaser_opts["workers"] = args.workers
    if args.known_runner_start:
        chaser_opts["runner_start"] = args.runner_start
    chaser = make_agent("chaser", c_level, city=args.city, **chaser_opts)
    runner = make_agent(
        "runner",
        r_level,
        city=args.city,
        max_cycles=args.T,
        n_candidates=args.runner_candidates,
        rrt_backend=args.rrt_backend,
    )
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
    timed_c, timed_r = Timed(chaser), Timed(runner)
    frames: list[np.ndarray] = []
    render_s = [0.0]
    n_steps = [0]
    keys: set[str] = set()

    def on_step(e: Any, obs: Any, infos: Any) -> None:
        t0 = time.perf_counter()
        if args.gif:
            u = e.unwrapped
            new = {f"chaser:{k}": v for k, v in chaser.overlays().items()}
            if args.show_runner:
                new.update({f"runner:{k}": v for k, v in runner.overlays().items()})
            for k in keys - set(new):
                u.set_overlay(k, None)
            for k, v in new.items():
                u.set_overlay(k, v)
            keys.clear()
            keys.update(new)
            frames.append(e.render())
        render_s[0] += time.perf_counter() - t0
        if n_steps[0] > 0:
            bar.update(1)
        n_steps[0] += 1

    from tqdm import tqdm

    bar = tqdm(total=args.T, desc=f"{c_name} chaser vs {r_name} runner", dynamic_ncols=True)
    res = run_episode(env, timed_c, timed_r, args.seed, options or None, on_step)
    bar.close()
    chaser.close()
    runner.close()
    env.close()

    gif_s = 0.0
    if args.gif:
        import imageio.v3 as iio

        t0 = time.perf_counter()
        hold = max(1, int(round(args.fps * 1.5)))  # keep the last frame on screen for 1.5 s
        seq = np.stack(frames + [frames[-1]] * hold)
        args.gif.parent.mkdir(parents=True, exist_ok=True)
        iio.imwrite(args.gif, seq, extension=".gif", duration=int(round(1000 / args.fps)), loop=0)
        gif_s = time.perf_counter() - t0

    city = env.unwrapped.city
    outcome = (
        f"DETECTED at step {res.detection_step}"
        if res.detected
        else f"not detected in {res.steps} steps"
    )
    print(
        f"{c_name} chaser vs {r_name} runner (K={args.K}, L={args.L}, gaze={args.gaze}): {outcome}"
    )
    print(
        f"episode {res.runtime_s:.1f} s: chaser {timed_c.seconds:.1f} s "
        f"({timed_c.seconds / max(timed_c.calls, 1):.2f} s/step), runner {timed_r.seconds:.1f} s, "
        f"render {render_s[0]:.1f} s"
        + (f", GIF {gif_s:.1f} s -> {args.gif}" if args.gif else "")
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
        "runtime_s": round(res.runtime_s, 3),
        "chaser_s": round(timed_c.seconds, 3),
        "runner_s": round(timed_r.seconds, 3),
        "render_s": round(render_s[0], 3),
        "gif": str(args.gif) if args.gif else None,
        "frames": len(frames),
    }
    print(json.dumps(summary))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
