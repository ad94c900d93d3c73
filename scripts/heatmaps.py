#!/usr/bin/env python
"""Path-density heat maps of the nested models (Fig. 2 of the paper, Section 7.1).  The
panels, outputs and resume rules are those of :mod:`planners.experiments.heatmaps`.

Example (the paper's setting)::

    python scripts/heatmaps.py --start J --goal B -K 128 -L 16 --samples 2048 \\
        --out results/heatmaps
"""

from __future__ import annotations

import argparse
from pathlib import Path

from planners.experiments.cli import (
    add_agent_flags,
    add_debug_flag,
    add_deprecated_alias,
    checked,
    fail,
    planner_options,
    run_cli,
)
from planners.experiments.heatmaps import PANELS, HeatmapConfig, run_heatmaps
from pursuit_env.city import load_city
from pursuit_env.config import DEFAULT_MAX_CYCLES

FLAGS = ("K", "L", "inner_M", "alpha", "rrt_backend")  # the planner options of the panels


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--start", default="J", help="chaser's start landmark (default J, top of the map)"
    )
    p.add_argument(
        "--goal", default="B", help="chaser's goal = runner's start landmark (default B, bottom)"
    )
    p.add_argument(
        "-T",
        type=int,
        default=DEFAULT_MAX_CYCLES,
        help="episode length, path steps (default %(default)s)",
    )
    p.add_argument("--samples", type=int, default=2048, help="paths for panels (a) and (b)")
    p.add_argument(
        "--batches", type=int, default=4, help="independent K-particle batches for panel (c)"
    )
    p.add_argument(
        "--decision-step",
        dest="t",
        type=int,
        default=3,
        metavar="t",
        help="the smartest chaser's decision step t of panels (d)-(e) (default 3; paper: t >= 3)",
    )
    add_deprecated_alias(p, "--t", "--decision-step", "t", int)  # the old name, kept working
    p.add_argument(
        "--panels",
        nargs="+",
        choices=sorted(PANELS),
        default=sorted(PANELS),
        help="panels to draw (default: all; d and e are computed together)",
    )
    p.add_argument("--grid", type=int, default=200, help="histogram cells per side (default 200)")
    p.add_argument(
        "--smooth", type=float, default=1.0, help="Gaussian smoothing in cells (0: none)"
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole run (default 0)")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="accepted for a uniform interface; ignored: the model calls run in this process",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory (re-use it to resume)")
    add_agent_flags(p, *FLAGS)
    add_debug_flag(p)
    args = p.parse_args(argv)
    if args.T >= 1 and not 0 <= args.t < args.T:
        fail(p, f"--decision-step must be in [0, T) = [0, {args.T}), got {args.t}")
    if args.start == args.goal:
        fail(p, "--start and --goal must differ")
    args.config = checked(p, args, lambda: config_of(args))
    return args


def config_of(args: argparse.Namespace) -> HeatmapConfig:
    """The run's :class:`HeatmapConfig` from the parsed flags (the library checks them)."""
    return HeatmapConfig(
        out=args.out,
        start=args.start,
        goal=args.goal,
        T=args.T,
        samples=args.samples,
        batches=args.batches,
        t=args.t,
        panels=tuple(args.panels),
        grid=args.grid,
        smooth=args.smooth,
        city=args.city,
        seed=args.seed,
        planner=planner_options(args),
    )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    city = load_city(args.city)  # CityError; an unknown landmark: UnknownLandmarkError
    for name in (args.start, args.goal):
        city.landmark(name)
    run_heatmaps(args.config)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
