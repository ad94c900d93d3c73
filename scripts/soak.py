"""Soak test: env steps and planner decisions in one process; RSS, file handles, processes.

    python scripts/soak.py --env-steps 1000000 --decisions 2000 --workers 2 --out results/soak.json

Prints the figures as JSON (see ``planners.soak.soak``).  Run it with ``--rrt-backend ompl`` to
check for leaked OMPL objects too: nanobind reports them on stderr at exit.
"""

from __future__ import annotations

import argparse
import json
import pathlib

from planners.soak import soak


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--env-steps", type=int, default=1_000_000)
    p.add_argument("--decisions", type=int, default=2_000)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--level", default="smart", help="chaser level of the planner phase")
    p.add_argument("-K", type=int, default=16)
    p.add_argument("-L", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=pathlib.Path, default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    if args.env_steps < 1 or args.decisions < 1:
        p.error("--env-steps and --decisions must be >= 1")
    result = soak(
        env_steps=args.env_steps,
        decisions=args.decisions,
        workers=args.workers,
        level=args.level,
        K=args.K,
        L=args.L,
        seed=args.seed,
    )
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
