#!/usr/bin/env python
"""RRT path-sampler benchmark: plans per second on Bremen between random landmark pairs.

Every plan is the whole pipeline of :class:`planners.rrt.PathSampler`: OMPL RRT with exact
motion checks, shortcutting, smoothing and the constant-speed walk.  Two numbers:

* **per plan**: each pair planned by its own ``sample()`` call, timed one by one (median, p95
  and mean milliseconds; ``plans_per_s`` = 1000 / mean);
* **batched**: the same pairs in one ``sample_many(..., n_steps=28)`` call, the agents' hot
  path (``batch_plans_per_s``).

The compile / warm-up cost (numba, first OMPL set-up) is paid before timing.  Usage::

    python scripts/bench_rrt.py --plans 3000 --seed 0
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planners.rrt import PathSampler  # noqa: E402
from pursuit_env.city import load_city  # noqa: E402


def landmark_pairs(n: int, rng: np.random.Generator, n_landmarks: int) -> np.ndarray:
    """``n`` random ordered pairs of distinct landmark indices, shape (n, 2)."""
    i = rng.integers(0, n_landmarks, n)
    j = (i + rng.integers(1, n_landmarks, n)) % n_landmarks
    return np.column_stack([i, j])


def bench_rrt(n_plans: int = 3000, seed: int = 0, city: str = "bremen") -> dict[str, Any]:
    """Time ``n_plans`` plans between random landmark pairs; returns a JSON-able dict."""
    if n_plans < 1:
        raise ValueError(f"n_plans must be >= 1, got {n_plans}")
    town = load_city(city)
    sampler = PathSampler(town)
    rng = np.random.default_rng(seed)
    pairs = landmark_pairs(n_plans, rng, len(town.landmark_names))
    xy = town.landmark_xy
    sampler.sample_many(xy[:3], xy[3:6], None, rng)  # warm-up: numba, OMPL set-up

    times = np.empty(n_plans)
    for k, (i, j) in enumerate(pairs):
        t0 = time.perf_counter()
        sampler.sample(xy[i], xy[j], None, rng)
        times[k] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sampler.sample_many(xy[pairs[:, 0]], xy[pairs[:, 1]], 28, rng)
    batch_s = time.perf_counter() - t0
    ms = times * 1e3
    return {
        "city": town.name,
        "plans": n_plans,
        "seed": seed,
        "plans_per_s": float(n_plans / times.sum()),
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "mean_ms": float(ms.mean()),
        "max_ms": float(ms.max()),
        "batch_plans_per_s": float(n_plans / batch_s),
        "rejected_paths": sampler.rejected_paths,
        "irregular_steps": sampler.irregular_steps,
        "config": {k: getattr(sampler.config, k) for k in sampler.config.__dataclass_fields__},
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--plans", type=int, default=3000, help="number of plans (default 3000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the pairs and of the planner")
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--out", type=Path, default=None, help="also write the result as JSON here")
    args = p.parse_args(argv)
    result = bench_rrt(args.plans, args.seed, args.city)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
