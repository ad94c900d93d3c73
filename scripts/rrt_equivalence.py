"""Do the two RRT backends sample the same distribution?  Two-sample tests per landmark pair.

For each start/goal pair, N plans per backend (:class:`planners.rrt.PathSampler`, backends
``compiled`` and ``ompl``), then four two-sample tests of "same distribution":

* KS on the raw RRT path length (:meth:`PathSampler.plan_raw`, goal attached, no shortcut);
* KS on the RRT iterations to solve (motion checks, :meth:`PathSampler.plan_raw`);
* KS on the walked path's length (the full pipeline, :meth:`PathSampler.sample_many`);
* chi-square on the walked path's **route signature**: for every building, the parity of the
  path's crossings with a ray from the building's representative point in a fixed generic
  direction, i.e. on which side of each building the route passed; the signatures are the
  categories
  of a 2 x k contingency table, categories with fewer than 10 paths in both samples together
  pooled into one.

The p-values are compared with a Bonferroni-corrected level ``alpha / (4 x pairs)``.
Deterministic: fixed seeds.  Usage::

    python scripts/rrt_equivalence.py -n 1000 --out results/rrt_equivalence.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from planners.experiments.cli import add_debug_flag, run_cli
from planners.experiments.equivalence import compare, markdown


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("-n", type=int, default=1000, help="plans per backend per pair")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="write the result as JSON here")
    add_debug_flag(p)
    args = p.parse_args(argv)
    if args.n < 2:
        p.error("-n must be >= 2")
    t0 = time.perf_counter()
    result = compare(args.n, args.seed)
    result["runtime_s"] = time.perf_counter() - t0
    print(markdown(result))
    print(
        f"min p = {result['min_p']:.3g}, Bonferroni level {result['bonferroni_level']:.3g}: "
        f"{'same distribution' if result['same_distribution'] else 'DIFFERENT'}"
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
