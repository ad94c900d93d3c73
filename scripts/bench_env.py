"""Throughput of the parallel pursuit env: steps per second with random actions, no rendering.

    python scripts/bench_env.py --seconds 5 --seed 0     # prints one JSON object

The measurement is :func:`planners.experiments.benchmarks.bench_env`; the JSON's ``target``
checks it against the env's speed target, ``TARGETS["env_steps_per_s"]`` of
:mod:`planners.experiments.benchmarks` (as ``scripts/benchmark.py`` does).
"""

from __future__ import annotations

import argparse
import json

from planners.experiments.benchmarks import bench_env, check_target
from planners.experiments.cli import add_debug_flag, run_cli


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring time (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random actions")
    add_debug_flag(parser)
    args = parser.parse_args(argv)
    result = bench_env(args.seconds, args.seed)
    result["target"] = check_target("env_steps_per_s", result["steps_per_s"])
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
