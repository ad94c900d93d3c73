#!/usr/bin/env python
"""Detection tournament (Table 1): every chaser level against every runner level, paired
restarts.  The protocols, outputs and resume rules are those of
:mod:`planners.experiments.tournament`.

Example::

    python scripts/tournament.py --protocol paper --restarts 50 --runner-path-seeds 20 \\
        -K 128 -L 16 --workers 2 --out results/tournament-paper
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from planners.experiments.cli import (
    add_agent_flags,
    add_debug_flag,
    checked,
    planner_options,
    run_cli,
)
from planners.experiments.tournament import (
    GAZE_RULES,
    TournamentConfig,
    run_tournament,
    summary_markdown,
)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--chasers",
        nargs="+",
        default=["smart", "smartest"],
        help="chaser levels: ints or names naive/smart/smartest, random, scripted, or "
        "ppo:PATH.zip / ppo-sample:PATH.zip (default: smart smartest)",
    )
    p.add_argument(
        "--runners",
        nargs="+",
        default=["naive", "smarter"],
        help="runner levels: ints or names naive/smarter/smartest, random, scripted, or "
        "ppo:PATH.zip / ppo-sample:PATH.zip (default: naive smarter)",
    )
    p.add_argument(
        "--protocol",
        choices=["general", "paper"],
        default="general",
        help="general: random paired starts/goals; paper: the original code's fixed scenario",
    )
    p.add_argument(
        "--restarts", type=int, default=50, help="restarts per scenario (chaser restarts for paper)"
    )
    p.add_argument(
        "-T", type=int, default=None, help="episode length (default: 28 general, 15 paper)"
    )
    p.add_argument(
        "--gaze",
        nargs="+",
        choices=list(GAZE_RULES),
        default=None,
        help="gaze rules: belief (the cone with the most belief mass), mean (the belief's "
        "weighted-mean direction; needs --direct), oracle (the ground-truth gaze) (default: "
        "belief for general, belief and oracle for paper)",
    )
    p.add_argument(
        "--runner-path-seeds",
        type=int,
        default=20,
        help="paper protocol: number of fixed runner paths per runner type",
    )
    p.add_argument(
        "--fov",
        type=float,
        default=None,
        help="env cone in degrees (default: 45 general, 40 paper)",
    )
    p.add_argument(
        "--model-fov",
        type=float,
        default=None,
        help="the planners' models' cone in degrees (default: 45, both protocols)",
    )
    p.add_argument(
        "--robust-actions",
        action="store_true",
        help="the planners choose float32 actions that the env carries out as planned where "
        "a planned move grazes a corner (makes the scored rollouts exact; default: off)",
    )
    p.add_argument(
        "--model-view-range",
        type=float,
        default=0.4,
        help="the planners' models' view range; inf: unlimited (default: 0.4)",
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole run")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (local backend) ")
    p.add_argument("--backend", choices=["local", "ray"], default="local", help="where units run")
    p.add_argument(
        "--direct", action="store_true", help="play real env episodes instead of scoring rollouts"
    )
    p.add_argument(
        "--path-bank",
        type=int,
        default=None,
        metavar="SIZE",
        help="opt-in speed-up: the chasers' runner models draw landmark-to-landmark paths "
        "from a bank of SIZE RRT paths per landmark pair (built once, saved in OUT); "
        "chaser plans and imagined chasers stay fresh (default: off)",
    )
    add_agent_flags(p)
    p.add_argument(
        "--summary-only",
        action="store_true",
        help="only rewrite summary.md/summary.json from the episodes already in --out",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory (re-use it to resume)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    args.config = checked(p, args, lambda: config_of(args))
    return args


def config_of(args: argparse.Namespace) -> TournamentConfig:
    """The run's :class:`TournamentConfig` from the parsed flags (the library checks them)."""
    return TournamentConfig(
        out=args.out,
        chasers=tuple(args.chasers),
        runners=tuple(args.runners),
        protocol=args.protocol,
        restarts=args.restarts,
        T=args.T,
        gaze=tuple(args.gaze or ()),
        runner_path_seeds=args.runner_path_seeds,
        fov=args.fov,
        city=args.city,
        seed=args.seed,
        workers=args.workers,
        backend=args.backend,
        direct=args.direct,
        path_bank=args.path_bank,
        planner=planner_options(args),
        model_view_range=args.model_view_range,
        model_fov=args.model_fov,
        robust_actions=args.robust_actions,
    )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    t0 = time.time()
    summary = run_tournament(args.config, summary_only=args.summary_only)
    print(summary_markdown(summary))
    if not args.summary_only:
        print(f"done in {time.time() - t0:.0f} s; episodes in {args.out / 'episodes.jsonl'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
