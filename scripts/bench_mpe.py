"""Throughput of mpe2's ``simple_tag_v3`` parallel env, for comparison with ``pursuit_v0``.

    python scripts/bench_mpe.py --seconds 5 --seed 0     # prints one JSON object

Measured as ``scripts/bench_env.py`` measures ``pursuit_v0``
(:func:`planners.experiments.benchmarks.bench_mpe`).  Needs the ``bench`` extra
(``pip install mpe2``); without it the result is ``{"skipped": reason}``.
"""

from __future__ import annotations

import argparse
import json

from planners.experiments.benchmarks import bench_mpe
from planners.experiments.cli import add_debug_flag, run_cli


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring time (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random actions")
    add_debug_flag(parser)
    args = parser.parse_args(argv)
    print(json.dumps(bench_mpe(args.seconds, args.seed), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
