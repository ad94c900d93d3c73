#!/usr/bin/env python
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
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planners.rrt import BACKENDS, PathSampler, RRTConfig  # noqa: E402
from pursuit_env.city import City, load_city  # noqa: E402

BREMEN_PAIRS = (("A", "I"), ("E", "I"), ("J", "B"), ("C", "G"), ("H", "D"), ("F", "A"))
TWO_CITY_PAIRS = (("W", "E"), ("S", "N"))
N_TESTS_PER_PAIR = 4
MIN_CATEGORY = 10  # route signatures seen fewer times (both samples) are pooled
RAY_ANGLE = 1.0  # direction of the rays of the route signature (radians)


def two_city() -> City:
    """The hand-made city of the tests (``tests/conftest.py``: ``two_city``)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from conftest import SMALL, SQUARE, TINY_LANDMARKS

    return City(name="two", buildings=(SQUARE, SMALL), landmarks=dict(TINY_LANDMARKS))


def route_signatures(city: City, paths: list[np.ndarray]) -> list[str]:
    """Per path: one bit per building, the parity of the path's crossings with a ray from the
    building's representative point in the fixed direction ``RAY_ANGLE`` (1 rad, generic: no
    map feature is aligned with it).  Paths passing a building on different sides differ in
    that building's bit."""
    c = np.array([b.representative_point().coords[0] for b in city.buildings])[:, None, :]
    d = np.array([np.cos(RAY_ANGLE), np.sin(RAY_ANGLE)])
    out = []
    for path in paths:
        p0, e = path[None, :-1], np.diff(path, axis=0)[None]
        # c + t d = p0 + s e  ->  solve for (t, s) per building and segment (Cramer's rule)
        den = e[..., 0] * d[1] - e[..., 1] * d[0]
        q = p0 - c
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (e[..., 0] * q[..., 1] - e[..., 1] * q[..., 0]) / den
            s = (d[0] * q[..., 1] - d[1] * q[..., 0]) / den
        hits = (den != 0) & (t > 0) & (s >= 0) & (s < 1)
        out.append("".join("1" if h % 2 else "0" for h in hits.sum(axis=1)))
    return out


def chi_square_routes(a: list[str], b: list[str]) -> tuple[float, int]:
    """p-value of the chi-square test of homogeneity on the route signatures, and the number
    of categories after pooling (p = 1 when there is a single category)."""
    count = Counter(a) + Counter(b)
    keep = sorted(k for k, c in count.items() if c >= MIN_CATEGORY)
    cats = keep + (["other"] if any(count[k] < MIN_CATEGORY for k in count) else [])
    if len(cats) < 2:
        return 1.0, len(cats)
    table = np.zeros((2, len(cats)))
    for row, sample in enumerate((a, b)):
        for s in sample:
            table[row, cats.index(s) if s in keep else len(cats) - 1] += 1
    table = table[:, table.sum(axis=0) > 0]
    if table.shape[1] < 2:
        return 1.0, int(table.shape[1])
    return float(stats.chi2_contingency(table).pvalue), int(table.shape[1])


def path_length(p: np.ndarray) -> float:
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def compare_pair(
    samplers: dict[str, PathSampler], start: str, goal: str, n: int, seed: int
) -> dict[str, Any]:
    """Both backends, ``n`` plans each, one pair: the four p-values and the means."""
    data: dict[str, dict[str, Any]] = {}
    for name, sampler in samplers.items():
        raw = sampler.plan_raw(start, [goal] * n, np.random.default_rng([seed, 1]))
        walks = sampler.sample_many(start, [goal] * n, None, np.random.default_rng([seed, 2]))
        data[name] = {
            "raw_length": raw.lengths(),
            "iterations": raw.iterations.astype(np.float64),
            "walk_length": np.array([path_length(p) for p in walks]),
            "routes": route_signatures(sampler.city, walks),
        }
    a, b = (data[k] for k in samplers)
    row: dict[str, Any] = {"pair": f"{start}->{goal}", "n": n}
    for key in ("raw_length", "iterations", "walk_length"):
        row[f"{key}_p"] = float(stats.ks_2samp(a[key], b[key]).pvalue)
        for name in samplers:
            row[f"{key}_mean_{name}"] = float(data[name][key].mean())
    row["routes_p"], row["route_categories"] = chi_square_routes(a["routes"], b["routes"])
    for name in samplers:
        top = Counter(data[name]["routes"]).most_common(1)[0]
        row[f"top_route_share_{name}"] = top[1] / n
    return row


def compare(
    n: int,
    seed: int = 0,
    alpha: float = 0.01,
    configs: dict[str, RRTConfig] | None = None,
    pairs: dict[str, tuple[City, tuple[tuple[str, str], ...]]] | None = None,
) -> dict[str, Any]:
    """Every pair; ``configs`` maps backend -> RRTConfig (default: the paper's for both, a
    different one per backend shows that the tests detect a difference)."""
    configs = configs or {name: RRTConfig() for name in BACKENDS}
    if pairs is None:
        pairs = {"bremen": (load_city("bremen"), BREMEN_PAIRS), "two": (two_city(), TWO_CITY_PAIRS)}
    n_pairs = sum(len(p) for _, p in pairs.values())
    level = alpha / (N_TESTS_PER_PAIR * n_pairs)
    rows = []
    for k, (city, city_pairs) in enumerate(pairs.values()):
        samplers = {
            name: PathSampler(city, cfg, name)  # type: ignore[arg-type]
            for name, cfg in configs.items()
        }
        for j, (s, g) in enumerate(city_pairs):
            row = compare_pair(samplers, s, g, n, seed + 1000 * k + j)
            row["city"] = city.name
            rows.append(row)
    p_min = min(
        min(r[f"{k}_p"] for k in ("raw_length", "iterations", "walk_length", "routes"))
        for r in rows
    )
    return {
        "n_per_backend_per_pair": n,
        "alpha": alpha,
        "bonferroni_level": level,
        "min_p": p_min,
        "same_distribution": bool(p_min >= level),
        "rows": rows,
    }


def markdown(result: dict[str, Any]) -> str:
    lines = [
        "| pair | raw RRT length (compiled / OMPL, p) | iterations (p) | walked length (p) "
        "| routes: categories, p |",
        "|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        cells = [f"{r['city']} {r['pair']}"]
        for key, fmt in (("raw_length", ".3f"), ("iterations", ".0f"), ("walk_length", ".3f")):
            cells.append(
                f"{r[f'{key}_mean_compiled']:{fmt}} / {r[f'{key}_mean_ompl']:{fmt}}, "
                f"p = {r[f'{key}_p']:.2g}"
            )
        cells.append(f"{r['route_categories']}, p = {r['routes_p']:.2g}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("-n", type=int, default=1000, help="plans per backend per pair")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="write the result as JSON here")
    args = p.parse_args(argv)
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
    raise SystemExit(main())
