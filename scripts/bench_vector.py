"""Throughput of the batched pursuit env (``pursuit_v0.vector_env``): env steps per second.

    python scripts/bench_vector.py --seconds 3 --seed 0 --sizes 1 64 1024   # prints JSON
    python scripts/bench_vector.py --sizes 1024 --threads 1 2              # numba thread counts
    python scripts/bench_vector.py --planner-sizes 4 16    # the runner vs a smart chaser per world

The measurement is :func:`planners.experiments.benchmarks.bench_vector`; ``scripts/benchmark.py
--only vector`` puts it side by side with the single env and mpe2's ``simple_tag``.
"""

from __future__ import annotations

import argparse
import json

from planners.errors import ExperimentConfigError
from planners.experiments.benchmarks import bench_vector
from planners.experiments.cli import add_debug_flag, run_cli


def _count(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ExperimentConfigError(
            f"--threads takes integers >= 1 or 'all', got {text!r}"
        ) from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="per size (default 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024])
    parser.add_argument(
        "--planner-sizes",
        type=int,
        nargs="*",
        default=[16],
        help="N of the runner role against a smart chaser per world (default 16; none: skip)",
    )
    parser.add_argument(
        "--threads",
        nargs="+",
        default=["1", "all"],
        help="numba thread counts to run each size on ('all': NUMBA_NUM_THREADS; default 1 all)",
    )
    add_debug_flag(parser)
    args = parser.parse_args(argv)
    threads = tuple(None if t == "all" else _count(t) for t in args.threads)
    sizes = tuple(args.sizes)
    out = bench_vector(
        args.seconds,
        args.seed,
        sizes,
        sizes,
        thread_counts=threads,
        planner_sizes=tuple(args.planner_sizes),
    )
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
