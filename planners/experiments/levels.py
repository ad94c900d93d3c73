"""The levels experiment's report: a tournament's episodes as a chaser x runner matrix of
detection rates with 95% Wilson intervals, exact McNemar tests between neighbouring levels, the
paper's claims read off the matrix, and a heat map with the numbers in its cells.

The matrix is read from the rows of a tournament's ``episodes.jsonl`` (one gaze rule, one
protocol), paired by restart (and by runner path in the paper protocol, :func:`pairing_key`): a
McNemar test compares two cells on the pairings both have.
Neighbouring levels are consecutive entries of the chaser (or runner) order given, so for
``chasers = ("naive", "smart", "smartest", "3")`` the tests are naive-smart, smart-smartest
and smartest-3, for every runner.

Strength per CPU-second (:func:`strength_per_cost`): for each level, its rate beside what it costs.
A chaser's rate is its detection rate pooled over the runners of the matrix; a runner's is its
evasion rate (1 - detection) pooled over the chasers.  Its cost is the mean wall time per
episode step of its episodes against the *first* listed opponent (the naive one, whose own
decisions cost well under a millisecond), from the rows' ``runtime_s`` (the episode's wall
time, one process, one numba thread in the experiment's runs) divided by the steps played
(``detection_step`` when detected, else ``T``).  A level-0 or level >= 1 runner plans once
per episode, so its cost per step is its decision's cost spread over the episode.

The claims (the paper's Table 1, general protocol):

* (i) the smart chaser detects the smarter runner less often than it detects the naive one;
* (ii) the smartest chaser detects the smarter runner more often than the smart chaser does;
* (iii) depth keeps paying: a level-3 chaser detects each runner more often than the smartest
  chaser, and a level-2 runner is detected less often than the smarter runner, by every
  chaser.

Each claim is reported as the two rates, the McNemar p-value and a verdict: ``holds`` (the
difference has the claimed sign and p < 0.05), ``opposite`` (the other sign, p < 0.05),
``not resolved`` (p >= 0.05), or ``not run`` (a cell is missing).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from planners.experiments.stats import mcnemar_exact, paired_difference_interval, wilson_interval

__all__ = [
    "ALPHA",
    "CLAIM_I",
    "CLAIM_II",
    "CROSSED_CAVEAT",
    "Cell",
    "read_rows",
    "levels_matrix",
    "pairing_key",
    "neighbour_tests",
    "claims",
    "matrix_markdown",
    "plot_matrix",
    "strength_per_cost",
    "cost_markdown",
    "plot_rate_vs_cost",
    "save_figure",
]

ALPHA = 0.05  # the level of the claims' verdicts

Cell = dict[str, Any]


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of an ``episodes.jsonl`` (a torn last line, from a run killed mid-write, is
    skipped)."""
    import json

    rows = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return rows


def pairing_key(row: dict[str, Any]) -> int | tuple[int, int]:
    """What pairs two cells' episodes: the restart, and in the paper protocol (rows with a
    ``runner_path``) the restart and the runner path."""
    path = row.get("runner_path")
    return int(row["restart"]) if path is None else (int(row["restart"]), int(path))


def _outcomes(rows: Iterable[dict[str, Any]], gaze: str) -> dict[tuple[str, str], dict[Any, bool]]:
    out: dict[tuple[str, str], dict[Any, bool]] = {}
    for r in rows:
        if r.get("gaze", gaze) != gaze:
            continue
        key = (str(r["chaser"]), str(r["runner"]))
        out.setdefault(key, {})[pairing_key(r)] = bool(r["detected"])
    return out


def levels_matrix(
    rows: Iterable[dict[str, Any]],
    chasers: Sequence[str],
    runners: Sequence[str],
    gaze: str = "belief",
) -> dict[tuple[str, str], Cell]:
    """Per (chaser, runner): ``detected``, ``n``, ``rate``, ``wilson`` (95%) and the per-restart
    outcomes (``outcomes``: :func:`pairing_key` -> detected); cells without rows are absent."""
    seen = _outcomes(rows, gaze)
    out: dict[tuple[str, str], Cell] = {}
    for c in chasers:
        for r in runners:
            got = seen.get((c, r))
            if not got:
                continue
            k, n = sum(got.values()), len(got)
            out[(c, r)] = {
                "detected": k,
                "n": n,
                "rate": k / n,
                "wilson": wilson_interval(k, n),
                "outcomes": got,
            }
    return out


def _paired(a: Cell, b: Cell) -> dict[str, Any]:
    common = sorted(set(a["outcomes"]) & set(b["outcomes"]))
    test = mcnemar_exact([a["outcomes"][i] for i in common], [b["outcomes"][i] for i in common])
    a_rate = sum(a["outcomes"][i] for i in common) / len(common) if common else float("nan")
    b_rate = sum(b["outcomes"][i] for i in common) / len(common) if common else float("nan")
    interval = paired_difference_interval(test["a_only"], test["b_only"], len(common))
    return {
        "pairs": len(common),
        "a_rate": a_rate,
        "b_rate": b_rate,
        "difference": b_rate - a_rate,
        "difference_95": list(interval),
        **test,
    }


def neighbour_tests(
    matrix: dict[tuple[str, str], Cell], chasers: Sequence[str], runners: Sequence[str]
) -> list[dict[str, Any]]:
    """McNemar tests between neighbouring chaser levels (per runner) and neighbouring runner
    levels (per chaser), on the restarts both cells have."""
    tests = []
    for r in runners:
        for c0, c1 in zip(chasers, chasers[1:], strict=False):
            if (c0, r) in matrix and (c1, r) in matrix:
                tests.append(
                    {"a": (c0, r), "b": (c1, r), **_paired(matrix[(c0, r)], matrix[(c1, r)])}
                )
    for c in chasers:
        for r0, r1 in zip(runners, runners[1:], strict=False):
            if (c, r0) in matrix and (c, r1) in matrix:
                tests.append(
                    {"a": (c, r0), "b": (c, r1), **_paired(matrix[(c, r0)], matrix[(c, r1)])}
                )
    return tests


def _verdict(a: Cell | None, b: Cell | None, claim: str, b_higher: bool) -> dict[str, Any]:
    """Claim: cell b's rate is higher (``b_higher``) or lower than cell a's."""
    if a is None or b is None:
        return {"claim": claim, "verdict": "not run"}
    t = _paired(a, b)
    diff = t["b_rate"] - t["a_rate"]
    if t["p_value"] >= ALPHA or diff == 0:
        verdict = "not resolved"
    else:
        verdict = "holds" if (diff > 0) == b_higher else "opposite"
    return {"claim": claim, "verdict": verdict, **t}


CLAIM_I = "(i) the smart chaser detects the smarter runner less often than the naive one"
CLAIM_II = "(ii) the smartest chaser detects the smarter runner more often than the smart one"


def claims(matrix: dict[tuple[str, str], Cell]) -> list[dict[str, Any]]:
    """The verdicts of claims (i)-(iii) (module docstring) on ``matrix``."""
    m = matrix.get
    out = [
        _verdict(
            m(("smart", "naive")),
            m(("smart", "smarter")),
            CLAIM_I,
            b_higher=False,
        ),
        _verdict(
            m(("smart", "smarter")),
            m(("smartest", "smarter")),
            CLAIM_II,
            b_higher=True,
        ),
    ]
    runners = sorted({r for _, r in matrix})
    for r in runners:
        out.append(
            _verdict(
                m(("smartest", r)),
                m(("3", r)),
                f"(iii) a level-3 chaser detects the {_name('runner', r)} runner more often than "
                "the smartest",
                b_higher=True,
            )
        )
    chasers = sorted({c for c, _ in matrix})
    for c in chasers:
        out.append(
            _verdict(
                m((c, "smarter")),
                m((c, "2")),
                f"(iii) a level-2 runner is detected by the {_name('chaser', c)} chaser less often "
                "than the smarter",
                b_higher=False,
            )
        )
    return [c for c in out if c["verdict"] != "not run" or c["claim"].startswith(("(i)", "(ii)"))]


def _name(role: str, spec: str) -> str:
    from planners.experiments.options import AgentSpec

    return AgentSpec(role, spec).name


CROSSED_CAVEAT = (
    "Paper protocol: every chaser restart meets every runner path, so the pairings form a "
    "crossed restarts x paths grid, not independent pairs. The Wilson intervals and McNemar "
    "p-values above take them for independent and are too narrow and too small; "
    "`scripts/per_path_report.py` gives the two-way bootstrap over restarts and paths."
)


def matrix_markdown(
    matrix: dict[tuple[str, str], Cell],
    chasers: Sequence[str],
    runners: Sequence[str],
    crossed: bool = False,
) -> str:
    """The matrix (rate, k/n and Wilson interval per cell), the neighbour tests and the claims,
    as Markdown; ``crossed`` (rows of the paper protocol, paired by restart and path) adds
    :data:`CROSSED_CAVEAT`."""
    lines = ["| chaser \\ runner | " + " | ".join(_name("runner", r) for r in runners) + " |"]
    lines.append("|---" * (len(runners) + 1) + "|")
    for c in chasers:
        cells = []
        for r in runners:
            x = matrix.get((c, r))
            if x is None:
                cells.append("–")
            else:
                lo, hi = x["wilson"]
                cells.append(f"{x['rate']:.2f} ({x['detected']}/{x['n']}) [{lo:.2f}, {hi:.2f}]")
        lines.append(f"| {_name('chaser', c)} | " + " | ".join(cells) + " |")
    lines += ["", "| A | B | pairs | rate A | rate B | only A | only B | McNemar p |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for t in neighbour_tests(matrix, chasers, runners):
        a = f"{_name('chaser', t['a'][0])} chaser vs {_name('runner', t['a'][1])} runner"
        b = f"{_name('chaser', t['b'][0])} chaser vs {_name('runner', t['b'][1])} runner"
        lines.append(
            f"| {a} | {b} | {t['pairs']} | {t['a_rate']:.2f} | {t['b_rate']:.2f} | "
            f"{t['a_only']} | {t['b_only']} | {t['p_value']:.3g} |"
        )
    lines += ["", "| claim | verdict | rates | McNemar p |", "|---|---|---|---|"]
    for cl in claims(matrix):
        if cl["verdict"] == "not run":
            lines.append(f"| {cl['claim']} | not run | – | – |")
        else:
            lines.append(
                f"| {cl['claim']} | {cl['verdict']} | {cl['a_rate']:.2f} → {cl['b_rate']:.2f} "
                f"({cl['pairs']} pairs) | {cl['p_value']:.3g} |"
            )
    if crossed:
        lines += ["", CROSSED_CAVEAT]
    return "\n".join(lines) + "\n"


def plot_matrix(
    matrix: dict[tuple[str, str], Cell],
    chasers: Sequence[str],
    runners: Sequence[str],
    path: str | Path,
    title: str = "",
) -> Path:
    """A heat map of the detection rates, each cell annotated with its rate, k/n and Wilson
    interval (matplotlib, Agg); returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    grid = np.full((len(chasers), len(runners)), np.nan)
    for i, c in enumerate(chasers):
        for j, r in enumerate(runners):
            if (c, r) in matrix:
                grid[i, j] = matrix[(c, r)]["rate"]
    fig, ax = plt.subplots(figsize=(1.9 * len(runners) + 2.2, 0.9 * len(chasers) + 1.6))
    im = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="viridis")
    for i, c in enumerate(chasers):
        for j, r in enumerate(runners):
            x = matrix.get((c, r))
            if x is None:
                ax.text(j, i, "not run", ha="center", va="center", color="grey", fontsize=8)
                continue
            lo, hi = x["wilson"]
            ax.text(
                j, i, f"{x['rate']:.2f}\n{x['detected']}/{x['n']}\n[{lo:.2f}, {hi:.2f}]",
                ha="center", va="center", fontsize=8,
                color="black" if x["rate"] > 0.55 else "white",
            )  # fmt: skip
    ax.set_xticks(range(len(runners)), [_name("runner", r) for r in runners])
    ax.set_yticks(range(len(chasers)), [_name("chaser", c) for c in chasers])
    ax.set_xlabel("runner")
    ax.set_ylabel("chaser")
    if title:
        ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, label="detection rate")
    return save_figure(fig, path)


def _steps(row: dict[str, Any]) -> int:
    if row.get("detected") and row.get("detection_step") is not None:
        return max(int(row["detection_step"]), 1)
    return int(row["T"])


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Lay ``fig`` out, write it to ``path`` (its folder made), close it; returns the path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def strength_per_cost(
    rows: Iterable[dict[str, Any]],
    chasers: Sequence[str],
    runners: Sequence[str],
    gaze: str = "belief",
) -> list[dict[str, Any]]:
    """One entry per level (chasers first, then runners): ``role``, ``level``, ``rate`` (a
    chaser's pooled detection rate, a runner's pooled evasion rate), ``n`` (its episodes in the
    matrix), ``s_per_step`` and ``s_per_episode`` (mean wall time against the first listed
    opponent; see the module docstring) and ``n_cost`` (the episodes that mean is over).
    Levels without rows are left out."""
    rows = [r for r in rows if r.get("gaze", gaze) == gaze]
    out: list[dict[str, Any]] = []
    for role, own, other in (("chaser", chasers, runners), ("runner", runners, chasers)):
        if not other:
            continue
        for level in own:
            mine = [r for r in rows if str(r[role]) == level]
            mine = [r for r in mine if str(r["runner" if role == "chaser" else "chaser"]) in other]
            if not mine:
                continue
            detected = sum(bool(r["detected"]) for r in mine)
            rate = detected / len(mine) if role == "chaser" else 1.0 - detected / len(mine)
            base = [
                r for r in mine if str(r["runner" if role == "chaser" else "chaser"]) == other[0]
            ]
            timed = [r for r in base if r.get("runtime_s") is not None]
            per_step = [float(r["runtime_s"]) / _steps(r) for r in timed]
            out.append(
                {
                    "role": role,
                    "level": level,
                    "rate": rate,
                    "n": len(mine),
                    "s_per_step": sum(per_step) / len(per_step) if per_step else float("nan"),
                    "s_per_episode": (
                        sum(float(r["runtime_s"]) for r in timed) / len(timed)
                        if timed
                        else float("nan")
                    ),
                    "n_cost": len(timed),
                }
            )
    return out


def cost_markdown(
    entries: Sequence[dict[str, Any]], chasers: Sequence[str], runners: Sequence[str]
) -> str:
    """:func:`strength_per_cost` as a Markdown table."""
    lines = [
        "| role | level | rate | episodes | s per step | s per episode | timed against |",
        "|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        vs = (
            f"{_name('runner', runners[0])} runner"
            if e["role"] == "chaser"
            else f"{_name('chaser', chasers[0])} chaser"
        )
        what = "detection" if e["role"] == "chaser" else "evasion"
        lines.append(
            f"| {e['role']} | {_name(e['role'], e['level'])} | {e['rate']:.2f} ({what}) | "
            f"{e['n']} | {e['s_per_step']:.3g} | {e['s_per_episode']:.3g} | "
            f"{vs} ({e['n_cost']}) |"
        )
    return "\n".join(lines) + "\n"


def plot_rate_vs_cost(entries: Sequence[dict[str, Any]], path: str | Path, title: str = "") -> Path:
    """Rate against wall time per step (log scale), one point per level, one panel per role
    (matplotlib, Agg); returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.6))
    for ax, role, ylabel in (
        (axes[0], "chaser", "detection rate (pooled over runners)"),
        (axes[1], "runner", "evasion rate (pooled over chasers)"),
    ):
        pts = [e for e in entries if e["role"] == role]
        ax.plot([e["s_per_step"] for e in pts], [e["rate"] for e in pts], "o-", color="C0")
        for e in pts:
            ax.annotate(_name(role, e["level"]), (e["s_per_step"], e["rate"]),
                        textcoords="offset points", xytext=(4, 4), fontsize=8)  # fmt: skip
        ax.set_xscale("log")
        ax.set_ylim(0.0, 1.0)
        ax.set_xlabel("wall time per episode step (s, one core)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{role}s", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path)
