#!/usr/bin/env python
"""RRT path-sampler benchmark: plans per second on Bremen between random landmark pairs, both
backends side by side in one run (per-plan ``sample()`` calls, one batched ``sample_many``
call, the compiled plan's stages and, with ``--breakdown``, OMPL's internals).  The
measurements and the JSON's fields are those of :mod:`planners.experiments.rrt_benchmark`;
the speed targets are ``planners.experiments.benchmarks.TARGETS`` (checked by
``scripts/benchmark.py``).  Usage::

    python scripts/bench_rrt.py --plans 3000 --seed 0 [--breakdown] [--backends compiled ompl]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from planners.experiments.cli import add_debug_flag, run_cli
from planners.experiments.rrt_benchmark import bench_rrt
from planners.rrt import BACKENDS


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--plans", type=int, default=3000, help="number of plans (default 3000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the pairs and of the planner")
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--out", type=Path, default=None, help="also write the result as JSON here")
    add_debug_flag(p)
    p.add_argument(
        "--backends", nargs="+", choices=BACKENDS, default=list(BACKENDS), help="backends to time"
    )
    p.add_argument(
        "--breakdown", action="store_true", help="also OMPL's cost per iteration (slower)"
    )
    args = p.parse_args(argv)
    result = bench_rrt(args.plans, args.seed, args.city, tuple(args.backends), args.breakdown)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
