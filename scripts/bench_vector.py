"""Throughput of the batched pursuit env (``pursuit_v0.vector_env``): env steps per second.

    python scripts/bench_vector.py --seconds 3 --seed 0 --sizes 1 64 1024   # prints JSON

The measurement is :func:`planners.experiments.benchmarks.bench_vector`; ``scripts/benchmark.py
--only vector`` puts it side by side with the single env and mpe2's ``simple_tag``.
"""

from __future__ import annotations

import argparse
import json

from planners.experiments.benchmarks import bench_vector
from planners.experiments.cli import add_debug_flag, run_cli


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="per size (default 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024])
    add_debug_flag(parser)
    args = parser.parse_args(argv)
    print(json.dumps(bench_vector(args.seconds, args.seed, tuple(args.sizes)), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
