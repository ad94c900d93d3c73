#!/usr/bin/env python
"""Behaviour cloning example: record the smart chaser's episodes against the naive runner as
a Minari dataset, fit a small MLP to its actions (MSE), and compare the clone's detection rate
with the random chaser's and the smart planner's on fresh paired seeds (95% Wilson intervals,
exact McNemar tests).  The library part is :mod:`planners.experiments.bc`; it needs the
optional extras ``data`` (Minari) and ``rl`` (torch).  Re-running with the same ``--out``
resumes the recorded and evaluated episodes.

Example::

    python scripts/bc_example.py --episodes 150 --eval-episodes 100 -K 16 -L 4 \\
        --workers 2 --out out/bc
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from planners.experiments.bc import (
    BCExampleConfig,
    BCTrainConfig,
    result_markdown,
    run_bc_example,
)
from planners.experiments.cli import (
    ScriptError,
    add_agent_flags,
    add_debug_flag,
    checked,
    planner_options,
    run_cli,
)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--episodes", type=int, default=150, help="recorded smart-chaser episodes")
    p.add_argument(
        "--eval-episodes", type=int, default=100, help="paired evaluation seeds per policy (100)"
    )
    add_agent_flags(p)  # the smart chaser's options (and the naive runner's rrt_backend)
    p.add_argument("-T", type=int, default=28, help="episode length (28)")
    p.add_argument("--seed", type=int, default=0, help="seed of the recorded episodes (0)")
    p.add_argument("--eval-seed", type=int, default=1, help="seed of the evaluation (1)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (1)")
    p.add_argument("--epochs", type=int, default=200, help="training epochs (200)")
    p.add_argument("--hidden", type=int, nargs="+", default=[64, 64], help="hidden sizes (64 64)")
    p.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (1e-3)")
    p.add_argument("--batch-size", type=int, default=256, help="minibatch size (256)")
    p.add_argument("--train-seed", type=int, default=0, help="seed of the MLP's training (0)")
    p.add_argument("--out", type=Path, required=True, help="output directory (re-use it to resume)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    args.planner = checked(p, args, lambda: planner_options(args))
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        train = BCTrainConfig(
            hidden=tuple(args.hidden),
            epochs=args.epochs,
            batch_size=args.batch_size,
            lr=args.lr,
            seed=args.train_seed,
        )
    except ValueError as exc:  # the user's training options
        raise ScriptError(str(exc)) from exc
    cfg = BCExampleConfig(
        out=args.out,
        episodes=args.episodes,
        eval_episodes=args.eval_episodes,
        planner=args.planner,
        T=args.T,
        seed=args.seed,
        eval_seed=args.eval_seed,
        workers=args.workers,
        train=train,
    )
    t0 = time.time()
    result = run_bc_example(cfg)
    print(result_markdown(result))
    print(f"done in {time.time() - t0:.0f} s; result in {args.out / 'result.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
