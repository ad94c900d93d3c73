"""The paper's scenario over many fixed runner paths: per-path detection rates.

In the paper protocol (:data:`planners.experiments.tournament.PAPER`) the runner follows one
fixed path per runner type and per ``runner_path_seeds`` seed, and the chaser restarts vary.
The paper's Table 1 reports one such path; :func:`per_path_table` pools every path (rate and
95% Wilson interval over all pairings) and gives each path's own rate, so that the paper's
number reads as one draw of a path-dependent quantity; :func:`plot_per_path` draws them and
:func:`per_path_markdown` tabulates them.

Every chaser restart meets every runner path, so the pairings form a crossed grid (restarts x
paths) whose cells are not independent: :func:`crossed_comparisons` compares two scenarios on
their grids with a two-way bootstrap over restarts and paths
(:func:`~planners.experiments.stats.crossed_bootstrap_difference`), beside McNemar's test over
the cells, which treats them as independent pairs.

Rows are those of a paper-protocol tournament's ``episodes.jsonl`` (``runner_path`` set).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from planners.errors import ExperimentConfigError
from planners.experiments.levels import CLAIM_I, CLAIM_II, save_figure
from planners.experiments.stats import crossed_bootstrap_difference, wilson_interval

__all__ = [
    "PAPER_TABLE1",
    "crossed_comparisons",
    "crossed_markdown",
    "per_path_markdown",
    "per_path_table",
    "plot_per_path",
]

PAPER_TABLE1: dict[str, tuple[int, int]] = {
    "smart chaser vs naive runner": (49, 50),
    "smart chaser vs smarter runner": (18, 50),
    "smartest chaser vs naive runner": (49, 50),
    "smartest chaser vs smarter runner": (28, 50),
}
"""The paper's Table 1: detections out of 50 chaser restarts, one runner path per scenario."""


def per_path_table(
    rows: Iterable[dict[str, Any]], n_boot: int = 0, rng: Any = None
) -> list[dict[str, Any]]:
    """One entry per (scenario, gaze) of the paper protocol's rows, in sorted order:
    ``detected`` and ``n`` pooled over every path and restart, ``rate``, ``wilson`` (95%; it
    takes the pairings for independent), ``paths`` (per path: ``path``, ``detected``, ``n``,
    ``rate``, in path order) and the quantiles of the per-path rates (``path_rate_min``,
    ``_q25``, ``_median``, ``_q75``, ``_max``).  With ``n_boot > 0`` also ``crossed``: the
    rate's 95% two-way bootstrap interval over the restarts x paths grid (``n_boot``
    replicates from the generator ``rng``; the restarts that have every path).  Raises
    :class:`~planners.errors.ExperimentConfigError` for rows without paths."""
    import numpy as np

    grids = _cells(rows)
    out = []
    for (scenario, gaze), cells in sorted(grids.items()):
        by_path: dict[int, list[bool]] = {}
        for (_, j), d in cells.items():
            by_path.setdefault(j, []).append(d)
        paths = [
            {"path": j, "detected": sum(v), "n": len(v), "rate": sum(v) / len(v)}
            for j, v in sorted(by_path.items())
        ]
        k = sum(int(p["detected"]) for p in paths)
        n = sum(int(p["n"]) for p in paths)
        q = np.percentile([p["rate"] for p in paths], [0, 25, 50, 75, 100])
        entry: dict[str, Any] = {
            "scenario": scenario,
            "gaze": gaze,
            "detected": k,
            "n": n,
            "rate": k / n,
            "wilson": list(wilson_interval(k, n)),
            "paths": paths,
        }
        for name, v in zip(("min", "q25", "median", "q75", "max"), q, strict=True):
            entry[f"path_rate_{name}"] = float(v)
        if n_boot > 0:
            g = _grid(grids[(scenario, gaze)])
            res = crossed_bootstrap_difference(np.zeros_like(g), g, n_boot, rng)
            entry["crossed"] = res["interval"]
        out.append(entry)
    return out


def _cells(rows: Iterable[dict[str, Any]]) -> dict[tuple[str, str], dict[tuple[int, int], bool]]:
    """Each (scenario, gaze)'s outcomes by (restart, path).  Raises
    :class:`~planners.errors.ExperimentConfigError` for a row without a path."""
    cells: dict[tuple[str, str], dict[tuple[int, int], bool]] = {}
    for r in rows:
        if r.get("runner_path") is None:
            raise ExperimentConfigError(
                f"row {r.get('scenario')!r} restart {r.get('restart')} has no runner_path: "
                "per-path rates need a paper-protocol tournament"
            )
        key = (str(r["scenario"]), str(r["gaze"]))
        cells.setdefault(key, {})[(int(r["restart"]), int(r["runner_path"]))] = bool(r["detected"])
    return cells


def _grid(cells: dict[tuple[int, int], bool]) -> Any:
    """The restarts x paths grid of one scenario's outcomes: every path, and the restarts
    that have them all (float 0/1)."""
    import numpy as np

    paths = sorted({j for _, j in cells})
    restarts = [i for i in sorted({i for i, _ in cells}) if all((i, j) in cells for j in paths)]
    if not restarts:
        raise ExperimentConfigError("no restart has every runner path: no crossed grid")
    return np.array([[cells[(i, j)] for j in paths] for i in restarts], dtype=float)


def per_path_markdown(table: Sequence[dict[str, Any]]) -> str:
    """The pooled rates beside the paper's and the spread of the per-path rates (Markdown);
    the two-way bootstrap interval too where the table has it."""
    crossed = any("crossed" in e for e in table)
    lines = [
        "| scenario | gaze | paper (one path) | pooled | 95% Wilson |"
        + (" 95% two-way bootstrap |" if crossed else "")
        + " paths | per-path rate: min / q25 / median / q75 / max |",
        "|---|---|---|---|---|---|---|" + ("---|" if crossed else ""),
    ]
    for e in table:
        paper = PAPER_TABLE1.get(e["scenario"])
        ptxt = f"{paper[0]}/{paper[1]} = {paper[0] / paper[1]:.2f}" if paper else "–"
        lo, hi = e["wilson"]
        spread = " / ".join(
            f"{e[f'path_rate_{q}']:.2f}" for q in ("min", "q25", "median", "q75", "max")
        )
        boot = ""
        if crossed:
            blo, bhi = e.get("crossed", (math.nan, math.nan))
            boot = f" [{blo:.2f}, {bhi:.2f}] |"
        lines.append(
            f"| {e['scenario']} | {e['gaze']} | {ptxt} | {e['detected']}/{e['n']} = "
            f"{e['rate']:.2f} | [{lo:.2f}, {hi:.2f}] |{boot} {len(e['paths'])} | {spread} |"
        )
    return "\n".join(lines) + "\n"


def plot_per_path(table: Sequence[dict[str, Any]], path: str | Path, title: str = "") -> Path:
    """One column per (scenario, gaze): each path's rate as a dot (spread sideways by a fixed
    rule, no randomness), the pooled rate with its interval as a bar (the two-way bootstrap's
    where the table has it, else Wilson's), and the paper's one-path rate as a red diamond
    (matplotlib, Agg); returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(1.5 * len(table) + 2.0, 4.2))
    for i, e in enumerate(table):
        rates = np.array([p["rate"] for p in e["paths"]])
        order = np.argsort(np.argsort(rates, kind="stable"), kind="stable")
        dx = 0.28 * ((order % 7) / 6.0 - 0.5)  # a fixed fan: equal rates do not hide each other
        ax.scatter(i + dx, rates, s=12, color="tab:blue", alpha=0.6, linewidths=0)
        lo, hi = e.get("crossed", e["wilson"])
        ax.errorbar(
            i, e["rate"], yerr=[[e["rate"] - lo], [hi - e["rate"]]], fmt="_", color="black",
            markersize=22, capsize=4, lw=1.5,
        )  # fmt: skip
        paper = PAPER_TABLE1.get(e["scenario"])
        if paper:
            ax.scatter([i + 0.32], [paper[0] / paper[1]], marker="D", color="tab:red", s=28)
    labels = [e["scenario"].replace(" vs ", " vs\n") + f"\n({e['gaze']})" for e in table]
    ax.set_xticks(range(len(table)), labels, fontsize=7)
    ax.set_ylim(-0.03, 1.03)
    ax.set_ylabel("detection rate")
    ax.scatter([], [], s=12, color="tab:blue", label="one runner path (its restarts)")
    bar = "two-way bootstrap" if all("crossed" in e for e in table) else "Wilson"
    ax.errorbar([], [], yerr=[], fmt="_", color="black", label=f"pooled, 95% {bar}")
    ax.scatter([], [], marker="D", color="tab:red", s=28, label="paper (one path)")
    ax.legend(fontsize=7, loc="lower left")
    if title:
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path)


# (A, B, claim or "", True where the claim says B's rate is higher): the paper's claims (i)
# and (ii) and the other two neighbour comparisons of its 2 x 2 matrix
COMPARISONS: tuple[tuple[str, str, str, bool], ...] = (
    (
        "smart chaser vs naive runner",
        "smart chaser vs smarter runner",
        CLAIM_I,
        False,
    ),
    (
        "smart chaser vs smarter runner",
        "smartest chaser vs smarter runner",
        CLAIM_II,
        True,
    ),
    ("smart chaser vs naive runner", "smartest chaser vs naive runner", "", True),
    ("smartest chaser vs naive runner", "smartest chaser vs smarter runner", "", False),
)


def crossed_comparisons(
    rows: Iterable[dict[str, Any]], n_boot: int, rng: Any
) -> list[dict[str, Any]]:
    """Per gaze rule and per pair of :data:`COMPARISONS` whose scenarios both have rows: the
    two rates, ``difference`` (B - A) with its 95% two-way bootstrap ``interval`` over the
    restarts x paths grid (``n_boot`` replicates from ``rng``), the grid's shape, and a
    ``verdict`` for the claims: ``holds`` (the interval excludes 0 on the claimed side),
    ``opposite`` (on the other side) or ``not shown``.  The grid is the restarts and paths
    that both scenarios have in full; raises
    :class:`~planners.errors.ExperimentConfigError` when that grid is empty."""

    cells = _cells(rows)
    out = []
    for gaze in sorted({g for _, g in cells}):
        for a_name, b_name, claim, b_higher in COMPARISONS:
            ca, cb = cells.get((a_name, gaze)), cells.get((b_name, gaze))
            if ca is None or cb is None:
                continue
            both = set(ca) & set(cb)
            ga = _grid({k: ca[k] for k in both})
            gb = _grid({k: cb[k] for k in both})
            restarts, paths = ga.shape
            res = crossed_bootstrap_difference(ga, gb, n_boot, rng)
            lo, hi = res["interval"]
            verdict = "not shown"
            if (lo > 0.0 and b_higher) or (hi < 0.0 and not b_higher):
                verdict = "holds"
            elif (hi < 0.0 and b_higher) or (lo > 0.0 and not b_higher):
                verdict = "opposite"
            out.append(
                {
                    "gaze": gaze,
                    "a": a_name,
                    "b": b_name,
                    "claim": claim,
                    "restarts": restarts,
                    "paths": paths,
                    "a_rate": float(ga.mean()),
                    "b_rate": float(gb.mean()),
                    **res,
                    "verdict": verdict if claim else "",
                }
            )
    return out


def crossed_markdown(comparisons: Sequence[dict[str, Any]]) -> str:
    """The comparisons of :func:`crossed_comparisons` as a Markdown table."""
    lines = [
        "| gaze | A | B | grid | rate A | rate B | B - A | 95% two-way bootstrap | claim |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in comparisons:
        lo, hi = c["interval"]
        claim = f"{c['claim']}: **{c['verdict']}**" if c["claim"] else ""
        lines.append(
            f"| {c['gaze']} | {c['a']} | {c['b']} | {c['restarts']} x {c['paths']} | "
            f"{c['a_rate']:.2f} | {c['b_rate']:.2f} | {c['difference']:+.3f} | "
            f"[{lo:+.3f}, {hi:+.3f}] | {claim} |"
        )
    return "\n".join(lines) + "\n"
