"""One episode of two scripted agents (greedy chaser vs greedy runner) in pursuit_v0.

    python scripts/demo_scripted.py                       # prints the outcome
    python scripts/demo_scripted.py --seed 3 --gif out/demo.gif

The chaser heads for the map centre and sweeps its gaze there; the runner walks straight to its
goal.  Both are :class:`pursuit_env.GreedyAgent` (no path planning; later issues swap in the
planner agents).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np


def run_episode(
    seed: int = 0, city: str = "bremen", gif: str | Path | None = None, max_cycles: int = 28
) -> dict[str, Any]:
    """Play one episode; return its outcome; write an animated GIF to ``gif`` if given."""
    from pursuit_env import GreedyAgent, pursuit_v0
    from pursuit_env.core import CHASER, RUNNER

    env = pursuit_v0.parallel_env(
        city=city, max_cycles=max_cycles, render_mode="rgb_array" if gif else None
    )
    x0, y0, x1, y1 = env.city.bounds
    agents = {
        CHASER: GreedyAgent(
            "chaser", speed=env.config.speed, centre=((x0 + x1) / 2, (y0 + y1) / 2)
        ),
        RUNNER: GreedyAgent("runner", speed=env.config.speed),
    }
    obs, infos = env.reset(seed=seed)
    for i, agent in enumerate(agents.values()):
        agent.reset(seed + i)
    frames: list[np.ndarray] = []
    if gif:
        frames.append(env.render())  # type: ignore[arg-type]
    returns = {a: 0.0 for a in agents}
    done = False
    while not done:
        actions = {a: agents[a].act(obs[a], infos[a]) for a in env.agents}
        obs, rewards, terms, truncs, infos = env.step(actions)
        for a, r in rewards.items():
            returns[a] += r
        done = all(terms[a] or truncs[a] for a in terms)
        if gif:
            frames.append(env.render())  # type: ignore[arg-type]
    world = env.world
    outcome = {
        "seed": seed,
        "city": env.city.name,
        "runner_goal": world.goal_name,
        "steps": world.t,
        "detected": world.detected,
        "runner_at_goal": world.at_goal,
        "returns": returns,
        "result": (
            f"chaser detected the runner at step {world.t}"
            if world.detected
            else f"runner evaded for {world.t} steps"
            + (" and reached its goal" if world.at_goal else "")
        ),
    }
    if gif:
        from PIL import Image

        path = Path(gif)
        path.parent.mkdir(parents=True, exist_ok=True)
        images = [Image.fromarray(f) for f in frames]
        fps = env.metadata["render_fps"]
        images[0].save(
            path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
        )
        outcome["gif"] = str(path)
    env.close()
    return outcome


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="One episode of two scripted agents.")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--city", default="bremen", help="bundled name or GeoJSON path")
    parser.add_argument("--max-cycles", type=int, default=28)
    parser.add_argument("--gif", default=None, help="write an animated GIF of the episode here")
    args = parser.parse_args(argv)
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
    sys.exit(main())
