#!/usr/bin/env python
"""Sample-budget sweep (Section 7.3, Figs. 4 and 5 of the paper): how to split a fixed number
K*L of runner samples between chaser particles K and runner samples per particle L.  The
design, outputs and resume rules are those of :mod:`planners.experiments.budget_sweep`.

Example (the paper's experiment)::

    python scripts/budget_sweep.py --restarts 10 --workers 16 --out results/budget-sweep
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from planners.experiments.budget_sweep import SweepConfig, print_trends, replot, run_budget_sweep
from planners.experiments.cli import (
    ScriptError,
    add_agent_flags,
    add_debug_flag,
    checked,
    planner_options,
    run_cli,
)
from pursuit_env.city import load_city
from pursuit_env.config import DEFAULT_MAX_CYCLES

FLAGS = ("inner_M", "alpha", "rrt_backend")  # the chaser's planner options (K, L: the pairs)


def parse_pair(text: str) -> tuple[int, int]:
    """``"128x16"`` -> ``(128, 16)``."""
    try:
        k, l_ = text.lower().split("x")
        pair = (int(k), int(l_))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"a (K, L) pair is written KxL, e.g. 128x16; got {text!r}"
        ) from None
    if min(pair) < 1:
        raise argparse.ArgumentTypeError(f"K and L must be >= 1, got {text!r}")
    return pair


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--budget",
        type=int,
        default=2048,
        help="total runner samples K*L per step; the default pairs are (budget/L, L) for "
        "L in 1, 4, 16, 64, 128, 256, 512 dividing it (default 2048: the paper's 7 pairs)",
    )
    p.add_argument(
        "--pairs",
        nargs="+",
        type=parse_pair,
        default=None,
        metavar="KxL",
        help="(K, L) pairs to run instead of the defaults, e.g. --pairs 64x1 16x4 (overrides "
        "--budget)",
    )
    p.add_argument("--restarts", type=int, default=10, help="restarts R per pair (default 10)")
    p.add_argument(
        "-T",
        type=int,
        default=DEFAULT_MAX_CYCLES,
        help="episode length, decision steps (default %(default)s)",
    )
    p.add_argument(
        "--chaser-level",
        default="2",
        help="chaser level: int >= 1 or name smart/smartest (default 2 = smartest)",
    )
    p.add_argument(
        "--chaser-start",
        default=None,
        metavar="LANDMARK",
        help="fixed chaser start landmark for every restart (default: drawn per restart from "
        "--seed, the same for every pair)",
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole run (default 0)")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="parallel processes, one unit each (local backend; each agent uses 1 worker)",
    )
    p.add_argument("--backend", choices=["local", "ray"], default="local", help="where units run")
    p.add_argument(
        "--logz-c",
        choices=["mean", "paper"],
        default="mean",
        help="which log Z^C Fig. 4 plots: 'mean' = log-mean-exp over all K*L (default), "
        "'paper' = the paper's sum over l (= mean + log L); summary.json has both",
    )
    p.add_argument(
        "--box-of",
        choices=["weights", "restarts"],
        default="weights",
        help="Fig. 5 boxes: 'weights' = log weights pooled over particles and restarts "
        "(default), 'restarts' = per-restart log Z",
    )
    p.add_argument(
        "--plot-only",
        action="store_true",
        help="compute nothing: re-plot and re-summarise every unit saved in --out",
    )
    p.add_argument(
        "--path-bank",
        type=int,
        default=None,
        metavar="SIZE",
        help="opt-in speed-up: draw the runner model's landmark-to-landmark paths from a bank of "
        "SIZE RRT paths per landmark pair (built once, saved in OUT) instead of fresh RRT calls; "
        "imagined chasers and chaser plans stay fresh (default: off, every path fresh)",
    )
    add_agent_flags(p, *FLAGS)
    p.add_argument("--out", type=Path, required=True, help="output directory (re-use it to resume)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    if not args.plot_only:
        args.config = checked(p, args, lambda: config_of(args))
    return args


def config_of(args: argparse.Namespace) -> SweepConfig:
    """The run's :class:`SweepConfig` from the parsed flags (the library checks them)."""
    return SweepConfig(
        out=args.out,
        budget=args.budget,
        pairs=None if args.pairs is None else tuple(args.pairs),
        restarts=args.restarts,
        T=args.T,
        chaser_level=args.chaser_level,
        chaser_start=args.chaser_start,
        city=args.city,
        seed=args.seed,
        workers=args.workers,
        backend=args.backend,
        logz_c=args.logz_c,
        box_of=args.box_of,
        path_bank=args.path_bank,
        planner=planner_options(args),
    )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.plot_only:
        print_trends(replot(args.out, args.logz_c, args.box_of))
        return 0
    config = args.config
    city = load_city(args.city)  # CityError
    if args.chaser_start is not None and args.chaser_start not in city.landmark_names:
        raise ScriptError(
            f"unknown chaser start {args.chaser_start!r}; landmarks: {', '.join(city.landmark_names)}"
        )
    t0 = time.time()
    summary = run_budget_sweep(config, sys.argv[1:] if argv is None else argv)
    print_trends(summary)
    print(f"done in {time.time() - t0:.0f} s; figures and summary.json in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
