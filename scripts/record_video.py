#!/usr/bin/env python
"""Record one episode of any pairing to an mp4 or a GIF, with the planners' beliefs drawn.

Each side is a planner level (chaser: naive, smart, smartest; runner: naive, smarter; or an int
level), ``scripted``, ``random`` or a saved SB3 model ``ppo:PATH.zip``.  The format follows the
extension of ``--out``: ``.gif`` (pillow, always available with the ``plot`` extra) or ``.mp4``
(needs ``imageio-ffmpeg``: ``pip install imageio-ffmpeg``).

Frame ``t`` shows the state at step ``t`` and, for a planner, the belief it holds when choosing
its action at ``t`` (``agent.overlays()``: imagined runner positions and paths, its plans,
drawn with ``env.unwrapped.set_overlay``); the last frame shows the end of the episode.
(PettingZoo's ``RecordVideoParallel`` needs moviepy, writes mp4 only and captures frames after
each step, i.e. before the agents' next decisions, so this script has its own writer.)

Seeds: ``--seed S`` plays the episode that ``pursuit_env.evaluation.run_episode(env, chaser,
runner, S)`` plays (same env, chaser and runner seeds).

Examples::

    python scripts/record_video.py --chaser smart --runner naive --seed 3 --out smart.gif
    python scripts/record_video.py --chaser ppo:runs/ppo-chaser/model.zip --runner smarter \\
        -T 28 --fps 4 --out learned.mp4
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

if TYPE_CHECKING:
    from planners.agents import Role

FORMATS = (".gif", ".mp4")


class VideoFormatError(RuntimeError):
    """The requested video format cannot be written here."""


def check_format(path: Path) -> str:
    """The format of ``path`` (``"gif"`` or ``"mp4"``); raises when it cannot be written."""
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise VideoFormatError(f"--out must end in .gif or .mp4, got {path.name!r}")
    if importlib.util.find_spec("imageio") is None:
        raise VideoFormatError('writing videos needs imageio: pip install -e ".[plot]"')
    if ext == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise VideoFormatError(
            "writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
            "or write a GIF instead: --out " + str(path.with_suffix(".gif"))
        )
    return ext[1:]


def write_video(path: Path, frames: list[Any], fps: float) -> None:
    """Write ``frames`` (``H x W x 3`` uint8) to ``path`` as GIF or mp4 (by extension)."""
    import imageio.v2 as imageio

    fmt = check_format(path)
    if not frames:
        raise ValueError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "gif":
        # pillow's GIF writer takes the frame duration in milliseconds; loop=0: forever
        imageio.mimsave(path, frames, format="GIF", duration=1000.0 / fps, loop=0)
        return
    h, w = frames[0].shape[:2]
    # yuv420p (playable everywhere) needs even sizes: pad by one pixel row/column if needed
    ph, pw = h % 2, w % 2
    if ph or pw:
        frames = [np.pad(f, ((0, ph), (0, pw), (0, 0)), mode="edge") for f in frames]
    imageio.mimsave(
        path,
        frames,
        format="FFMPEG",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,
    )


def build_agent(role: str, spec: str, args: argparse.Namespace) -> Any:
    """An agent from a spec: planner level, ``scripted``, ``random`` or ``ppo:PATH.zip``."""
    if spec.startswith("ppo:"):
        from pursuit_env.sb3_policy import SB3Policy

        return SB3Policy(spec[4:])
    if spec in ("scripted", "random"):
        from pursuit_env import load_city
        from pursuit_env.wrappers import resolve_opponent

        return resolve_opponent(spec, role, load_city(args.city))
    from planners import make_agent

    return make_agent(
        cast("Role", role),
        spec,
        city=args.city,
        K=args.K,
        L=args.L,  # type: ignore[arg-type]
        n_candidates=args.n_candidates,
        max_cycles=args.T,
        fov_deg=args.fov,
        rrt_backend=args.rrt_backend,
    )


def record_episode(
    env: Any,
    chaser: Any,
    runner: Any,
    seed: int,
    options: dict[str, Any] | None = None,
    overlays: bool = True,
) -> dict[str, Any]:
    """Play one episode of the parallel ``env`` (``render_mode="rgb_array"``) and collect its
    frames; returns ``{"frames", "detected", "detection_step", "steps"}``."""
    from pursuit_env.core import CHASER, RUNNER
    from pursuit_env.evaluation import episode_seeds

    env_seed, c_seed, r_seed = episode_seeds(seed)  # as run_episode does
    obs, infos = env.reset(seed=env_seed, options=options)
    chaser.reset(seed=c_seed)
    runner.reset(seed=r_seed)
    agents = {CHASER: chaser, RUNNER: runner}
    shown: set[str] = set()
    frames: list[np.ndarray] = []
    detected_at: int | None = None
    steps = 0
    while env.agents:
        actions = {a: agents[a].act(obs[a], infos[a]) for a in (CHASER, RUNNER)}
        if overlays:
            shown = _show_overlays(env, agents, shown)
        frames.append(env.render())
        obs, _, term, _, infos = env.step(actions)
        steps += 1
        if term[CHASER] and detected_at is None:
            detected_at = steps
    frames.append(env.render())
    return {
        "frames": frames,
        "detected": detected_at is not None,
        "detection_step": detected_at,
        "steps": steps,
    }


def _show_overlays(env: Any, agents: dict[str, Any], shown: set[str]) -> set[str]:
    """Set every agent's current overlays on the env (keys prefixed by the agent), removing
    the ones it no longer reports."""
    now: set[str] = set()
    for name, agent in agents.items():
        get = getattr(agent, "overlays", None)
        if not callable(get):
            continue
        for key, ov in get().items():
            k = f"{name}/{key}"
            env.unwrapped.set_overlay(k, ov)
            now.add(k)
    for k in shown - now:
        env.unwrapped.set_overlay(k, None)
    return now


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
        help="runner: naive|smarter|<int>|scripted|random|ppo:PATH.zip (default: naive)",
    )
    p.add_argument("--out", type=Path, required=True, help="video file, .gif or .mp4")
    p.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    p.add_argument("--fps", type=float, default=4.0, help="frames per second (default 4)")
    p.add_argument(
        "-K", type=int, default=128, help="planner chaser particles (default 128, paper)"
    )
    p.add_argument(
        "-L", type=int, default=16, help="runner samples per particle (default 16, paper)"
    )
    p.add_argument("-T", type=int, default=28, help="episode length (default 28, paper)")
    p.add_argument(
        "--n-candidates", type=int, default=64, help="paths a smarter runner weighs (default 64)"
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--fov", type=float, default=45.0, help="view cone in degrees (default 45)")
    p.add_argument("--size", type=int, default=512, help="frame size in pixels (default 512)")
    p.add_argument("--chaser-start", default=None, help="landmark the chaser starts at")
    p.add_argument("--runner-start", default=None, help="landmark the runner starts at")
    p.add_argument("--runner-goal", default=None, help="landmark the runner heads for")
    p.add_argument("--no-overlay", action="store_true", help="do not draw the planners' beliefs")
    p.add_argument(
        "--rrt-backend", choices=("compiled", "ompl"), default="compiled",
        help="RRT path sampler: compiled kernel (default) or OMPL's RRT (the reference)",
    )  # fmt: skip
    args = p.parse_args(argv)
    if args.fps <= 0:
        p.error("--fps must be > 0")
    try:
        check_format(args.out)  # fail before playing a long episode
    except VideoFormatError as exc:
        p.error(str(exc))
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
    chaser = build_agent("chaser", args.chaser, args)
    runner = build_agent("runner", args.runner, args)
    names = {
        "chaser_start": args.chaser_start,
        "runner_start": args.runner_start,
        "runner_goal": args.runner_goal,
    }
    options = {k: v for k, v in names.items() if v is not None} or None
    result = record_episode(env, chaser, runner, args.seed, options, overlays=not args.no_overlay)
    for agent in (chaser, runner):
        if callable(getattr(agent, "close", None)):
            agent.close()
    env.close()
    write_video(args.out, result["frames"], args.fps)
    info = {k: v for k, v in result.items() if k != "frames"}
    print(json.dumps({"video": str(args.out), "frames": len(result["frames"]), **info}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
