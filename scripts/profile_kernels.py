#!/usr/bin/env python
"""Profile the compiled planning kernels with Linux ``perf``: which compiled function holds the
time of a plan or a decision (:mod:`planners.experiments.profiling`).

The kernels are compiled afresh into a temporary cache (numba gives the addresses of what it
compiled in this process only), a perf map names them, and ``perf record`` samples this
process only while the workload runs, after the compile.  Prints each library's share of the
samples (numba's compiled code is ``[JIT]``) and the top symbols as JSON.
Usage::

    python scripts/profile_kernels.py --workload plans --plans 3000 --repeat 10
    python scripts/profile_kernels.py --workload smart --decisions 200 --data /tmp/smart.data
    python scripts/profile_kernels.py --workload vector --envs 1024 --steps 2000

``perf report -i <data>`` then reads the same recording (while the map file still exists).
"""

from __future__ import annotations

import os
import tempfile

if __name__ == "__main__":  # run as a script (not imported): before any kernel module loads,
    # a fresh kernel cache, so that every kernel compiles in this process
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="pursuit-profile-")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402

from planners.experiments.cli import add_debug_flag, run_cli  # noqa: E402
from planners.experiments.profiling import (  # noqa: E402
    perf_libraries,
    perf_report,
    plans_workload,
    profile_window,
    smart_workload,
    vector_workload,
    write_perf_map,
)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--workload", choices=("plans", "smart", "vector"), default="plans")
    p.add_argument("--plans", type=int, default=3000, help="plans: landmark pairs per batch")
    p.add_argument("--repeat", type=int, default=10, help="plans: batches (default 10)")
    p.add_argument("--decisions", type=int, default=200, help="smart: decisions at (16, 4)")
    p.add_argument("--envs", type=int, default=1024, help="vector: worlds per batched step")
    p.add_argument("--steps", type=int, default=2000, help="vector: batched steps")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frequency", type=int, default=999, help="perf's sampling rate, Hz")
    p.add_argument("--top", type=int, default=25, help="symbols to print")
    p.add_argument("--data", default=None, help="perf.data path (default: a temporary file)")
    add_debug_flag(p)
    args = p.parse_args(argv)
    for name in ("plans", "repeat", "decisions", "envs", "steps", "top"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if args.workload == "plans":
        load = plans_workload(args.plans, args.repeat, args.seed)
    elif args.workload == "smart":
        load = smart_workload(args.decisions, args.seed)
    else:
        load = vector_workload(args.envs, args.steps, args.seed)
    print("compiling the kernels afresh (about a minute)...", file=sys.stderr)
    load.warm()
    perf_map = write_perf_map()
    data = args.data or os.path.join(tempfile.mkdtemp(prefix="pursuit-perf-"), "perf.data")
    seconds = profile_window(load.work, data, args.frequency)
    result = {
        "workload": args.workload,
        "units": load.units,
        "us_per_unit": seconds / load.units * 1e6,
        "perf_data": data,
        "perf_map": str(perf_map),
        "by_library": [{"percent": pct, "library": name} for pct, name in perf_libraries(data)],
        "top": [{"percent": pct, "symbol": name} for pct, name in perf_report(data, args.top)],
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
