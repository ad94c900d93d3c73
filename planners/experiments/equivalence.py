"""Statistical equivalence of the two RRT backends (compiled and OMPL): two-sample tests on
raw RRT path length, iterations to solve and walked path length (Kolmogorov-Smirnov) and on a
discrete route signature (chi-square), over landmark pairs on Bremen and on a hand-made city,
Bonferroni-corrected.  ``scripts/rrt_equivalence.py`` runs it; the tests call it at small and
(slow) full size.  Needs scipy (extra ``dev``).
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from planners.rrt import BACKENDS, PathSampler, RRTConfig
from pursuit_env.city import City, load_city

__all__ = [
    "BREMEN_PAIRS",
    "TWO_CITY_PAIRS",
    "two_city",
    "route_signatures",
    "chi_square_routes",
    "compare",
    "markdown",
]

BREMEN_PAIRS = (("A", "I"), ("E", "I"), ("J", "B"), ("C", "G"), ("H", "D"), ("F", "A"))
TWO_CITY_PAIRS = (("W", "E"), ("S", "N"))
N_TESTS_PER_PAIR = 4
MIN_CATEGORY = 10  # route signatures seen fewer times (both samples) are pooled
RAY_ANGLE = 1.0  # direction of the rays of the route signature (radians)


def two_city() -> City:
    """The hand-made city of the tests (``tests/conftest.py``'s ``two_city``): the unit square
    with the building [0.4, 0.6]^2, a small one [0.1, 0.2] x [0.7, 0.8] and four landmarks."""
    from shapely.geometry import Polygon

    square = Polygon([(0.4, 0.4), (0.6, 0.4), (0.6, 0.6), (0.4, 0.6)])
    small = Polygon([(0.1, 0.7), (0.2, 0.7), (0.2, 0.8), (0.1, 0.8)])
    landmarks = {"W": (0.1, 0.5), "E": (0.9, 0.5), "S": (0.5, 0.1), "N": (0.5, 0.9)}
    return City(name="two", buildings=(square, small), landmarks=landmarks)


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
    from scipy import stats

    return float(stats.chi2_contingency(table).pvalue), int(table.shape[1])


def path_length(p: np.ndarray) -> float:
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def compare_pair(
    samplers: dict[str, PathSampler], start: str, goal: str, n: int, seed: int
) -> dict[str, Any]:
    """Both backends, ``n`` plans each, one pair: the four p-values and the means."""
    from scipy import stats as scipy_stats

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
        row[f"{key}_p"] = float(scipy_stats.ks_2samp(a[key], b[key]).pvalue)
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
