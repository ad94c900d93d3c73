"""Statistics of the experiments: binomial intervals, paired tests, trend intervals."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = [
    "wilson_interval",
    "mcnemar_exact",
    "paired_difference_interval",
    "crossed_bootstrap_difference",
    "t_quantile_975",
    "slope",
    "nanmean",
    "trend",
]

Z975 = 1.959963984540054  # standard normal 97.5% quantile


def wilson_interval(successes: int, n: int, z: float = Z975) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion (``(0, 1)`` when ``n == 0``)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def paired_difference_interval(
    a_only: int, b_only: int, n: int, z: float = Z975
) -> tuple[float, float]:
    """95% interval of ``rate_b - rate_a`` for ``n`` paired binary outcomes with ``a_only``
    pairs where only a succeeds and ``b_only`` where only b does: the adjusted Wald interval of
    Bonett & Price (2012), which adds one to each discordant count and two to ``n``
    (``(-1, 1)`` when ``n == 0``), clipped to [-1, 1]."""
    if n == 0:
        return (-1.0, 1.0)
    m = n + 2
    p12, p21 = (a_only + 1) / m, (b_only + 1) / m
    d = p21 - p12
    half = z * math.sqrt(max(p12 + p21 - d * d, 0.0) / m)
    return (max(-1.0, d - half), min(1.0, d + half))


def crossed_bootstrap_difference(
    a: Any, b: Any, n_boot: int, rng: np.random.Generator, level: float = 0.95
) -> dict[str, Any]:
    """``mean(b) - mean(a)`` for outcomes on a crossed grid (``a[i, j]``, ``b[i, j]``: rows =
    one factor, e.g. chaser restarts, columns = the other, e.g. runner paths; the two grids are
    paired cell by cell) and its percentile interval from a two-way bootstrap: each replicate
    draws the rows and the columns with replacement, independently, the same draw for both
    grids.  The cells of such a grid share their row's and their column's draws, so they are
    not independent pairs; a test that treats them so (McNemar's over the cells) is too
    confident.  The two-way bootstrap keeps both sources of variation (it is conservative:
    its variance counts the cell noise more than once).  Returns ``difference``,
    ``interval`` ``[lo, hi]`` at ``level`` and ``n_boot``."""
    x = np.asarray(b, dtype=np.float64) - np.asarray(a, dtype=np.float64)
    if x.ndim != 2 or x.size == 0 or np.shape(a) != np.shape(b):
        raise ValueError(
            f"a and b must be equal non-empty 2-D grids, got {np.shape(a)}, {np.shape(b)}"
        )
    if n_boot < 1 or not 0.0 < level < 1.0:
        raise ValueError(f"need n_boot >= 1 and 0 < level < 1, got {n_boot}, {level}")
    n_r, n_c = x.shape
    w_r = rng.multinomial(n_r, np.full(n_r, 1.0 / n_r), size=n_boot)  # row draw counts
    w_c = rng.multinomial(n_c, np.full(n_c, 1.0 / n_c), size=n_boot)
    reps = np.einsum("br,rc,bc->b", w_r, x, w_c) / (n_r * n_c)
    lo, hi = np.quantile(reps, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return {"difference": float(x.mean()), "interval": [float(lo), float(hi)], "n_boot": n_boot}


def mcnemar_exact(a: Iterable[bool], b: Iterable[bool]) -> dict[str, Any]:
    """Exact (binomial) two-sided McNemar test on paired outcomes.

    Returns the discordant counts ``b_only`` (a False, b True) and ``a_only`` and the p-value
    ``P(X <= min | X ~ Bin(n_discordant, 1/2))`` doubled (capped at 1).
    """
    a_, b_ = list(a), list(b)
    if len(a_) != len(b_):
        raise ValueError("paired outcomes must have equal length")
    a_only = sum(1 for x, y in zip(a_, b_, strict=True) if x and not y)
    b_only = sum(1 for x, y in zip(a_, b_, strict=True) if y and not x)
    n = a_only + b_only
    if n == 0:
        return {"a_only": 0, "b_only": 0, "p_value": 1.0}
    k = min(a_only, b_only)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return {"a_only": a_only, "b_only": b_only, "p_value": min(1.0, 2 * tail)}


# two-sided 95% quantiles of Student's t by degrees of freedom (no scipy needed)
_T975 = {
    1: 12.706,
    2: 4.303,
    3: 3.182,
    4: 2.776,
    5: 2.571,
    6: 2.447,
    7: 2.365,
    8: 2.306,
    9: 2.262,
    10: 2.228,
    12: 2.179,
    15: 2.131,
    20: 2.086,
    30: 2.042,
    60: 2.000,
}


def t_quantile_975(df: int) -> float:
    """Student's t 97.5% quantile (conservative: the next tabulated df below; 1.96 past 120)."""
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    if df > 120:
        return 1.96
    return _T975[max(k for k in _T975 if k <= df)]


def slope(t: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of ``y`` over ``t`` on the finite entries (NaN with fewer than 2)."""
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(t[ok], y[ok], 1)[0])


def nanmean(a: np.ndarray, axis: int) -> np.ndarray:
    """Mean over finite entries (NaN where none)."""
    a = np.where(np.isfinite(a), a, np.nan)
    cnt = np.sum(np.isfinite(a), axis=axis)
    s = np.nansum(a, axis=axis)
    return np.where(cnt > 0, s / np.maximum(cnt, 1), np.nan)


FLOAT_NOISE = 1e-9  # relative size of a change that is floating-point noise, not a trend


def trend(t: np.ndarray, per_restart: np.ndarray) -> dict[str, Any]:
    """Least-squares slope over t of the restart mean, with a 95% t-interval from the spread of
    the per-restart slopes, and a verdict: falls / rises / flat (the interval holds 0, or the
    slope and both bounds lie within floating-point noise of 0).

    Noise: ``noise_slope = FLOAT_NOISE * scale / span``, where ``scale`` is the largest
    ``|value|`` in the data and ``span`` the range of ``t`` (at least 1): a slope that small
    changes the values by less than ``1e-9`` of their size over the whole run (a quantity
    constant up to rounding gets slopes like ``+8e-18`` with an interval just as narrow).
    """
    mean = nanmean(per_restart, axis=0)
    s = slope(t, mean)
    slopes = np.array([slope(t, y) for y in per_restart])
    slopes = slopes[np.isfinite(slopes)]
    data = np.asarray(per_restart, dtype=np.float64)
    finite = data[np.isfinite(data)]
    scale = float(np.max(np.abs(finite))) if finite.size else 0.0
    tt = np.asarray(t, dtype=np.float64)
    span = max(float(tt.max() - tt.min()), 1.0) if tt.size else 1.0
    noise = FLOAT_NOISE * scale / span

    def within_noise(*values: float) -> bool:
        return all(math.isfinite(v) and abs(v) <= noise for v in values)

    if slopes.size >= 2:
        half = t_quantile_975(slopes.size - 1) * float(np.std(slopes, ddof=1))
        half /= math.sqrt(slopes.size)
        ci = [s - half, s + half]
        if within_noise(s, *ci):
            verdict = "flat (within floating-point noise of 0)"
        elif ci[1] < 0:
            verdict = "falls"
        elif ci[0] > 0:
            verdict = "rises"
        else:
            verdict = "flat (95% CI holds 0)"
    else:
        ci = [math.nan, math.nan]
        if within_noise(s):
            verdict = "flat (within floating-point noise of 0)"
        else:
            verdict = "undecided (one restart: no interval)"
    n3 = max(1, len(t) // 3)
    return {
        "slope_per_step": s,
        "slope_ci95": ci,
        "verdict": verdict,
        "noise_slope": noise,
        "first_third_mean": float(np.nanmean(mean[:n3])),
        "last_third_mean": float(np.nanmean(mean[-n3:])),
    }
