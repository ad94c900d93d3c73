#!/usr/bin/env python
"""Record planner episodes as a local Minari dataset: one role's planner plays that role's Gym
id (``pursuit_env/Chaser-v0`` or ``Runner-v0``) against a named opponent.  Seeds, files and
resume rules are those of :mod:`planners.experiments.datasets` (needs ``pip install
'pursuit[data]'``).

Example::

    python scripts/record_dataset.py --role chaser --level smart --opponent naive \\
        -K 16 -L 4 --runner-candidates 16 --episodes 100 --workers 2 --out out/smart-chaser \\
        --dataset-id pursuit/smart-chaser-v0
    # then: MINARI_DATASETS_PATH=out/smart-chaser/datasets python -c \\
    #   "import minari; print(minari.load_dataset('pursuit/smart-chaser-v0').total_steps)"
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from planners.experiments.cli import (
    add_agent_flags,
    add_debug_flag,
    checked,
    planner_options,
    run_cli,
)
from planners.experiments.datasets import DatasetConfig, record_dataset
from pursuit_env.config import DEFAULT_MAX_CYCLES


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--role", choices=["chaser", "runner"], default="chaser", help="recorded role")
    p.add_argument(
        "--level",
        default="smart",
        help="recorded agent: a planner level (chaser naive/smart/smartest, runner "
        "naive/smarter/smartest, or an int), or a named baseline (random, scripted); "
        "default smart",
    )
    p.add_argument(
        "--opponent",
        default="naive",
        help="the other role: a registered opponent name (planner levels, random, scripted); "
        "default naive",
    )
    add_agent_flags(p)  # every planner of the run: the recorded agent and a planner opponent
    p.add_argument(
        "-T",
        "--max-cycles",
        dest="T",
        type=int,
        default=DEFAULT_MAX_CYCLES,
        help=f"episode length (default {DEFAULT_MAX_CYCLES})",
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--episodes", type=int, default=100, help="episodes to record (100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole run (0)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (1)")
    p.add_argument(
        "--dataset-id",
        default=None,
        help="Minari dataset id (default pursuit/<level>-<role>-v0)",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory (re-use it to resume)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    args.config = checked(p, args, lambda: config_of(args))
    return args


def config_of(args: argparse.Namespace) -> DatasetConfig:
    """The run's :class:`DatasetConfig` from the parsed flags (the library checks them)."""
    return DatasetConfig(
        out=args.out,
        role=args.role,
        level=args.level,
        opponent=args.opponent,
        episodes=args.episodes,
        seed=args.seed,
        workers=args.workers,
        T=args.T,
        city=args.city,
        dataset_id=args.dataset_id,
        planner=planner_options(args),
    )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    t0 = time.time()
    summary = record_dataset(args.config)
    shown = {k: v for k, v in summary.items() if k not in ("args", "env_kwargs")}
    print(json.dumps(shown, indent=2))
    print(
        f"done in {time.time() - t0:.0f} s ({summary['ran']} episodes run, "
        f"{summary['skipped']} already done); load with "
        f"MINARI_DATASETS_PATH={summary['datasets_path']} and "
        f"minari.load_dataset({summary['dataset_id']!r})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
