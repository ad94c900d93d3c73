#!/usr/bin/env python
"""Sample-budget sweep (Section 7.3, Figs. 4 and 5 of the paper): how to split a fixed number
K*L of runner samples between chaser particles K and runner samples per particle L.

Design.  For every (K, L) pair (default: K*L = 2048 with L = 1, 4, 16, 64, 128, 256, 512, the
paper's seven pairs) and every restart r = 0..R-1, one *unit* rolls a chaser of level
``--chaser-level`` (default 2, the smartest chaser) through a whole episode of T steps with
``pursuit_env.evaluation.rollout``: detection is switched off and the runner stands still, so
the chaser plans all T steps (its moves never depend on the runner before a detection).
Restart r uses the same chaser start and the same agent seed for every (K, L): the budgets are
paired.  At each decision step t the unit records, from the agent's diagnostics:

* ``log_zc_paper``: the paper's formula  log( 1/K sum_k sum_l w^C_kl w^R_kl )  (a sum over l,
  without 1/L), computed in log space;
* ``log_zc``: log-mean-exp of w^C w^R over all K*L samples (mean over l) -- the estimate of
  the chaser's normaliser Z^C, comparable across budgets.  It equals ``log_zc_paper - log L``
  and is what Fig. 4 plots (``--logz-c paper`` plots the paper's formula instead);
* ``log_zr``: log( 1/(KL) sum w^R ), log-mean-exp of the runner weights;
* ``chaser_ess``: fractional ESS of the K chaser particle weights (ESS / K), and
  ``runner_ess``: fractional ESS of the K*L runner weights (ESS / (K L));
* the K particle log weights and the K x L runner log weights and chaser visibility counts
  (for the box plots of Fig. 5).

Output (all in ``--out``): ``units/<K>x<L>-r<restart>.npz`` (one file per unit, written
atomically), ``rows.jsonl`` (one summary row per finished unit, appended as it finishes),
``config.json``, ``fig4_logz_ess.png`` (top: log Z^R_t left, log Z^C_t right, averaged over
restarts as in the paper; bottom: fractional ESS of the runner (left) and chaser (right)
weights; one line per (K, L)), ``fig5_boxplots.png`` (box plots per time step of the runner
(left) and chaser particle (right) log weights, one row per (K, L)) and ``summary.json``
(per-step means and trend statistics: least-squares slopes over t with 95% intervals from the
spread of per-restart slopes, to compare with the paper's trends: log Z^C falls over time,
log Z^R is flat, the chaser's ESS rises).

Resume.  Re-running with the same ``--out`` skips every unit whose file exists; a unit whose
file is missing is (re)computed.  ``--restarts`` and ``--pairs`` may grow between runs; the
arguments that change results (seed, T, level, city, chaser start, alpha) may not.

Cost.  A level-2 unit plans K + 2 K L RRT paths per step (K chaser plans, K L runner paths,
K L imagined naive chasers): 118,000 to 172,000 RRT calls per unit at K*L = 2048, T = 28, and
about 8.8 million for the paper-size sweep (7 pairs x 10 restarts; the paper counts the
4 million runner paths).  One (128, 16) unit took about 3.5 minutes on one core (2 min CPU).
Use ``--workers`` (one process per unit) or ``--backend ray`` on a cluster.

Example (the paper's experiment)::

    python scripts/budget_sweep.py --restarts 10 --workers 16 --out results/budget-sweep
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from experiment_utils import JsonlLog, run_units, unit_seed  # noqa: E402

DEFAULT_LS = (1, 4, 16, 64, 128, 256, 512)  # the paper's L values at K*L = 2048
UNIT_ARRAYS = (
    "t",
    "log_zc",
    "log_zc_paper",
    "log_zr",
    "chaser_ess",
    "runner_ess",
    "step_s",
)


# -- pairs -----------------------------------------------------------------------------------
def parse_pair(text: str) -> tuple[int, int]:
    """``"128x16"`` -> ``(128, 16)``."""
    try:
        k, l_ = text.lower().split("x")
        pair = (int(k), int(l_))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"a (K, L) pair is written KxL, e.g. 128x16; got {text!r}"
        ) from None
    if min(pair) < 1:
        raise argparse.ArgumentTypeError(f"K and L must be >= 1, got {text!r}")
    return pair


def default_pairs(budget: int) -> list[tuple[int, int]]:
    """The paper's L values with K = budget / L (those that divide the budget)."""
    pairs = [(budget // L, L) for L in DEFAULT_LS if budget >= L and budget % L == 0]
    if not pairs:
        raise SystemExit(f"no default (K, L) pairs for --budget {budget}; give --pairs")
    return pairs


def unit_name(K: int, L: int, restart: int) -> str:
    return f"{K}x{L}-r{restart}"


def chaser_start_for(names: tuple[str, ...], seed: int, restart: int, fixed: str | None) -> str:
    """The chaser's start landmark of a restart (the same for every budget)."""
    if fixed is not None:
        return fixed
    rng = np.random.default_rng(unit_seed(seed, "chaser-start", restart))
    return str(names[int(rng.integers(len(names)))])


# -- one unit (top level: picklable for process pools and Ray) ---------------------------------
def step_record(diagnostics: dict[str, Any], alpha: float) -> dict[str, Any]:
    """What one decision step contributes (from a level >= 1 chaser's diagnostics)."""
    from planners.inference import ess, log_mean_exp, log_sum_exp

    d = diagnostics
    p_logw = np.asarray(d["particle_log_weights"], dtype=np.float64)  # (K,)
    r_logw = np.asarray(d["runner_log_weights"], dtype=np.float64)  # (K, L)
    vis = np.asarray(d["visible_steps"])  # (K, L)
    K, L = r_logw.shape
    joint = (r_logw + alpha * vis).reshape(-1)  # log w^C_kl w^R_kl
    log_zc = float(log_mean_exp(joint))
    return {
        "t": int(d["t"]),
        "log_zc": log_zc,
        "log_zc_paper": float(log_sum_exp(joint)) - math.log(K),
        "log_zc_particles": float(log_mean_exp(p_logw)),  # = log_zc; a consistency check
        "log_zr": float(log_mean_exp(r_logw.reshape(-1))),
        "chaser_ess": float(ess(p_logw)) / K,
        "runner_ess": float(ess(r_logw.reshape(-1))) / (K * L),
        "particle_log_weights": p_logw,
        "runner_log_weights": r_logw.astype(np.float32),
        "visible_steps": vis.astype(np.int16),
    }


def sweep_unit(
    K: int,
    L: int,
    restart: int,
    seed: int,
    chaser_start: str,
    level: int,
    T: int,
    city: str,
    alpha: float,
    out_file: str,
    step_bar: bool = False,
    path_bank: str | None = None,
    rrt_backend: str = "compiled",
) -> dict[str, Any]:
    """Roll one chaser out at (K, L) and save its per-step records to ``out_file`` (npz)."""
    from planners import make_agent
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import rollout

    agent = make_agent(
        "chaser",
        level,
        city=city,
        K=K,
        L=L,
        max_cycles=T,
        alpha=alpha,
        workers=1,
        runner_path_bank=path_bank,
        rrt_backend=rrt_backend,
    )
    steps: list[dict[str, Any]] = []
    clock = [time.perf_counter()]
    bar = None
    if step_bar:
        from tqdm import tqdm

        bar = tqdm(total=T, desc=f"  {unit_name(K, L, restart)} steps", leave=False, position=1)

    def record(policy: Any) -> dict[str, Any]:
        now = time.perf_counter()
        rec = step_record(policy.diagnostics, alpha)
        rec["step_s"] = now - clock[0]
        clock[0] = now
        steps.append(rec)
        if bar is not None:
            bar.update(1)
        return {"t": rec["t"]}

    def env_factory(**kw: Any) -> Any:
        return pursuit_v0.parallel_env(city=city, max_cycles=T, **kw)

    traj = rollout(env_factory, agent, "chaser", seed, {"chaser_start": chaser_start}, record)
    agent.close()
    if bar is not None:
        bar.close()
    arrays: dict[str, Any] = {k: np.array([s[k] for s in steps]) for k in UNIT_ARRAYS}
    for k in ("particle_log_weights", "runner_log_weights", "visible_steps"):
        arrays[k] = np.stack([s[k] for s in steps])
    check = np.array([s["log_zc_particles"] for s in steps])
    if not np.allclose(check, arrays["log_zc"], rtol=1e-9, atol=1e-9):
        raise AssertionError("log-mean-exp of the particle weights differs from that of w^C w^R")
    meta = {
        "K": K,
        "L": L,
        "restart": restart,
        "seed": seed,
        "chaser_start": chaser_start,
        "level": level,
        "T": T,
        "alpha": alpha,
        "runtime_s": traj.runtime_s,
    }
    save_npz_atomic(
        Path(out_file), positions=traj.positions, gazes=traj.gazes, meta=json.dumps(meta), **arrays
    )
    return {
        **meta,
        "file": Path(out_file).name,
        **{
            k: arrays[k].tolist()
            for k in ("log_zc", "log_zc_paper", "log_zr", "chaser_ess", "runner_ess")
        },
    }


def save_npz_atomic(path: Path, **arrays: Any) -> None:
    """Write an npz so that the file is either complete or absent (tmp file, then rename)."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_unit(path: Path) -> dict[str, Any]:
    with np.load(path) as z:
        out = {k: z[k] for k in z.files if k != "meta"}
        out.update(json.loads(str(z["meta"])))
    return out


# -- aggregation -------------------------------------------------------------------------------
def _slope(t: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(t[ok], y[ok], 1)[0])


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
    if df > 120:
        return 1.96
    return _T975[max(k for k in _T975 if k <= df)]


def trend(t: np.ndarray, per_restart: np.ndarray) -> dict[str, Any]:
    """Least-squares slope over t of the restart mean, with a 95% t-interval from the spread of
    the per-restart slopes, and a verdict: falls / rises / flat (the interval holds 0)."""
    mean = _nanmean(per_restart, axis=0)
    slope = _slope(t, mean)
    slopes = np.array([_slope(t, y) for y in per_restart])
    slopes = slopes[np.isfinite(slopes)]
    if slopes.size >= 2:
        half = t_quantile_975(slopes.size - 1) * float(np.std(slopes, ddof=1))
        half /= math.sqrt(slopes.size)
        ci = [slope - half, slope + half]
        verdict = "falls" if ci[1] < 0 else ("rises" if ci[0] > 0 else "flat (95% CI holds 0)")
    else:
        ci = [math.nan, math.nan]
        verdict = "undecided (one restart: no interval)"
    n3 = max(1, len(t) // 3)
    return {
        "slope_per_step": slope,
        "slope_ci95": ci,
        "verdict": verdict,
        "first_third_mean": float(np.nanmean(mean[:n3])),
        "last_third_mean": float(np.nanmean(mean[-n3:])),
    }


def _nanmean(a: np.ndarray, axis: int) -> np.ndarray:
    """Mean over finite entries (NaN where none)."""
    a = np.where(np.isfinite(a), a, np.nan)
    cnt = np.sum(np.isfinite(a), axis=axis)
    s = np.nansum(a, axis=axis)
    return np.where(cnt > 0, s / np.maximum(cnt, 1), np.nan)


def aggregate(units: dict[tuple[int, int], list[dict[str, Any]]]) -> dict[str, Any]:
    """Per-(K, L) curves averaged over restarts (the paper's mean of per-restart log Z)."""
    out: dict[str, Any] = {}
    for (K, L), us in sorted(units.items(), key=lambda kv: (-kv[0][0], kv[0][1])):
        T = min(len(u["t"]) for u in us)
        t = us[0]["t"][:T].astype(np.float64)
        entry: dict[str, Any] = {
            "K": K,
            "L": L,
            "restarts": sorted(int(u["restart"]) for u in us),
            "t": t.astype(int).tolist(),
            "runtime_s_mean": float(np.mean([u["runtime_s"] for u in us])),
        }
        trends = {}
        for k in ("log_zc", "log_zc_paper", "log_zr", "chaser_ess", "runner_ess"):
            per = np.stack([u[k][:T] for u in us])
            entry[k] = _nanmean(per, axis=0).tolist()
            if per.shape[0] > 1:
                entry[k + "_se"] = (
                    np.nanstd(per, axis=0, ddof=1) / math.sqrt(per.shape[0])
                ).tolist()
            if k != "log_zc_paper":  # same slope as log_zc
                trends[k] = trend(t, per)
        entry["trends"] = trends
        out[f"{K}x{L}"] = entry
    return out


# -- plots -------------------------------------------------------------------------------------
def _colors(n: int) -> list[Any]:
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis")
    return [cmap(i / max(1, n - 1) * 0.9) for i in range(n)]


def plot_fig4(agg: dict[str, Any], path: Path, logz_c: str, level: int) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    zc_key = "log_zc" if logz_c == "mean" else "log_zc_paper"
    panels = [
        (axes[0, 0], "log_zr", r"$\log \bar Z^R_t$ (middlemost, runner)", r"$\log \bar Z^R_t$"),
        (
            axes[0, 1],
            zc_key,
            r"$\log \bar Z^C_t$ (outermost, chaser)"
            + (
                "\nlog-mean-exp over all K·L"
                if logz_c == "mean"
                else "\npaper's formula, sum over l"
            ),
            r"$\log \bar Z^C_t$",
        ),
        (axes[1, 0], "runner_ess", "fractional ESS of the K·L runner weights", "ESS / (K L)"),
        (axes[1, 1], "chaser_ess", "fractional ESS of the K chaser particles", "ESS / K"),
    ]
    colors = _colors(len(agg))
    for ax, key, title, ylabel in panels:
        for e, c in zip(agg.values(), colors, strict=True):
            t = np.array(e["t"])
            y = np.array(e[key])
            ax.plot(t, y, color=c, lw=1.6, label=f"K={e['K']}, L={e['L']} (R={len(e['restarts'])})")
            se_key = key + "_se"
            if se_key in e:
                se = np.array(e[se_key])
                ax.fill_between(t, y - se, y + se, color=c, alpha=0.15, lw=0)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("decision step t")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0, 1].legend(fontsize=8, loc="best")
    fig.suptitle(
        f"Budget sweep, level-{level} chaser: mean over restarts (bands: ±1 s.e.)", fontsize=11
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_fig5(
    units: dict[tuple[int, int], list[dict[str, Any]]], path: Path, box_of: str, logz_c: str
) -> None:
    import matplotlib.pyplot as plt

    pairs = sorted(units, key=lambda p: (-p[0], p[1]))
    fig, axes = plt.subplots(
        len(pairs),
        2,
        figsize=(13, 1.9 * len(pairs) + 1.2),
        sharex=True,
        sharey="col",
        squeeze=False,
    )
    flier = {"markersize": 1.5, "alpha": 0.3, "markeredgewidth": 0.3}
    zc_key = "log_zc" if logz_c == "mean" else "log_zc_paper"
    for row, (K, L) in zip(axes, pairs, strict=True):
        us = units[(K, L)]
        T = min(len(u["t"]) for u in us)
        t = us[0]["t"][:T]
        for ax, side in zip(row, ("runner", "chaser"), strict=True):
            data = []
            for i in range(T):
                if box_of == "weights":
                    key = "runner_log_weights" if side == "runner" else "particle_log_weights"
                    v = np.concatenate([np.ravel(u[key][i]) for u in us]).astype(np.float64)
                else:
                    key = "log_zr" if side == "runner" else zc_key
                    v = np.array([u[key][i] for u in us], dtype=np.float64)
                data.append(v[np.isfinite(v)])
            ax.boxplot(data, positions=t, widths=0.6, flierprops=flier, manage_ticks=False)
            ax.grid(alpha=0.3)
            if side == "runner":
                ax.set_ylabel(f"K={K}\nL={L}", rotation=0, ha="right", va="center", fontsize=9)
    what = (
        "log weights pooled over particles and restarts"
        if box_of == "weights"
        else "per-restart log Z (quantiles over restarts)"
    )
    axes[0, 0].set_title(f"runner: {'log w^R' if box_of == 'weights' else 'log Z^R_t'}")
    axes[0, 1].set_title(f"chaser: {'particle log w^C' if box_of == 'weights' else 'log Z^C_t'}")
    for ax in axes[-1]:
        ax.set_xlabel("decision step t")
    fig.suptitle(f"Box plots per time step: {what}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _jsonable(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_jsonable(v) for v in x]
    return x


def report(
    out: Path, keys: Collection[tuple[int, int, int]] | None, logz_c: str, box_of: str, level: int
) -> dict[str, Any]:
    """Load the finished units (all of them when ``keys`` is None), plot, write summary.json."""
    import matplotlib

    matplotlib.use("Agg")
    files = sorted((out / "units").glob("*.npz"))
    units: dict[tuple[int, int], list[dict[str, Any]]] = {}
    for f in files:
        u = load_unit(f)
        if keys is not None and (u["K"], u["L"], u["restart"]) not in keys:
            continue
        units.setdefault((int(u["K"]), int(u["L"])), []).append(u)
    if not units:
        raise SystemExit(f"no finished units in {out / 'units'}")
    for us in units.values():
        us.sort(key=lambda u: u["restart"])
    agg = aggregate(units)
    plot_fig4(agg, out / "fig4_logz_ess.png", logz_c, level)
    plot_fig5(units, out / "fig5_boxplots.png", box_of, logz_c)
    summary = {
        "plotted_log_zc": {
            "mean": "log-mean-exp of w^C w^R over all K*L samples (= paper's formula - log L)",
            "paper": "the paper's formula log(1/K sum_k sum_l w^C w^R)",
        }[logz_c],
        "box_plots": box_of,
        "paper_trends": {
            "log_zc": "falls over time",
            "log_zr": "flat",
            "chaser_ess": "rises over the episode",
        },
        "pairs": agg,
    }
    (out / "summary.json").write_text(json.dumps(_jsonable(summary), indent=1))
    return summary


def print_trends(summary: dict[str, Any]) -> None:
    print("\n| K | L | R | log Z^C slope | log Z^R slope | chaser ESS slope | runtime/unit |")
    print("|---|---|---|---|---|---|---|")
    for e in summary["pairs"].values():
        tr = e["trends"]
        cells = [
            f"{tr[k]['slope_per_step']:+.3g} ({tr[k]['verdict']})"
            for k in ("log_zc", "log_zr", "chaser_ess")
        ]
        print(
            f"| {e['K']} | {e['L']} | {len(e['restarts'])} | "
            + " | ".join(cells)
            + f" | {e['runtime_s_mean']:.0f} s |"
        )


# -- the run -----------------------------------------------------------------------------------
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--budget",
        type=int,
        default=2048,
        help="total runner samples K*L per step; the default pairs are (budget/L, L) for "
        "L in 1, 4, 16, 64, 128, 256, 512 dividing it (default 2048: the paper's 7 pairs)",
    )
    p.add_argument(
        "--pairs",
        nargs="+",
        type=parse_pair,
        default=None,
        metavar="KxL",
        help="(K, L) pairs to run instead of the defaults, e.g. --pairs 64x1 16x4 (overrides "
        "--budget)",
    )
    p.add_argument("--restarts", type=int, default=10, help="restarts R per pair (default 10)")
    p.add_argument("-T", type=int, default=28, help="episode length, decision steps (default 28)")
    p.add_argument(
        "--chaser-level",
        default="2",
        help="chaser level: int >= 1 or name smart/smartest (default 2 = smartest)",
    )
    p.add_argument(
        "--chaser-start",
        default=None,
        metavar="LANDMARK",
        help="fixed chaser start landmark for every restart (default: drawn per restart from "
        "--seed, the same for every pair)",
    )
    p.add_argument(
        "--alpha", type=float, default=1.0, help="utility scale alpha of the models (default 1)"
    )
    p.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole run (default 0)")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="parallel processes, one unit each (local backend; each agent uses 1 worker)",
    )
    p.add_argument("--backend", choices=["local", "ray"], default="local", help="where units run")
    p.add_argument(
        "--logz-c",
        choices=["mean", "paper"],
        default="mean",
        help="which log Z^C Fig. 4 plots: 'mean' = log-mean-exp over all K*L (default), "
        "'paper' = the paper's sum over l (= mean + log L); summary.json has both",
    )
    p.add_argument(
        "--box-of",
        choices=["weights", "restarts"],
        default="weights",
        help="Fig. 5 boxes: 'weights' = log weights pooled over particles and restarts "
        "(default), 'restarts' = per-restart log Z",
    )
    p.add_argument(
        "--plot-only",
        action="store_true",
        help="compute nothing: re-plot and re-summarise every unit saved in --out",
    )
    p.add_argument(
        "--path-bank",
        type=int,
        default=None,
        metavar="M",
        help="opt-in speed-up: draw the runner model's landmark-to-landmark paths from a bank of "
        "M RRT paths per landmark pair (built once, saved in OUT) instead of fresh RRT calls; "
        "imagined chasers and chaser plans stay fresh (default: off, every path fresh)",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory (re-use it to resume)")
    p.add_argument(
        "--rrt-backend", choices=("compiled", "ompl"), default="compiled",
        help="RRT path sampler: compiled kernel (default) or OMPL's RRT (the reference)",
    )  # fmt: skip
    args = p.parse_args(argv)
    if args.restarts < 1 or args.T < 1 or args.budget < 1:
        p.error("--restarts, -T and --budget must be >= 1")
    return args


def _identity(args: argparse.Namespace, level: int) -> dict[str, Any]:
    """The arguments that change what a unit computes: a resumed run must keep them."""
    return {
        "seed": args.seed,
        "T": args.T,
        "chaser_level": level,
        "city": args.city,
        "chaser_start": args.chaser_start,
        "alpha": args.alpha,
        "path_bank": args.path_bank,
    }


def _drop_stale_rows(rows_file: Path, units_dir: Path) -> None:
    """Remove rows whose unit file is gone (it will be recomputed and its row re-appended)."""
    if not rows_file.exists():
        return
    keep, dropped = [], 0
    for line in rows_file.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if (units_dir / row["file"]).exists():
            keep.append(line)
        else:
            dropped += 1
    if dropped:
        tmp = rows_file.with_name(rows_file.name + ".tmp")
        tmp.write_text("".join(line + "\n" for line in keep))
        os.replace(tmp, rows_file)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from planners.agents import parse_level

    level = parse_level("chaser", args.chaser_level)
    if level < 1:
        raise SystemExit("--chaser-level must be >= 1 (a naive chaser has no weights)")
    out: Path = args.out
    units_dir = out / "units"
    units_dir.mkdir(parents=True, exist_ok=True)
    if args.plot_only:
        cfg = (
            json.loads((out / "config.json").read_text()) if (out / "config.json").exists() else {}
        )
        summary = report(out, None, args.logz_c, args.box_of, cfg.get("chaser_level", level))
        print_trends(summary)
        return 0

    pairs = args.pairs if args.pairs is not None else default_pairs(args.budget)
    if args.pairs is not None and len({K * L for K, L in pairs}) > 1:
        print(f"note: the pairs' budgets K*L differ: {[K * L for K, L in pairs]}", file=sys.stderr)
    identity = _identity(args, level)
    cfg_file = out / "config.json"
    if cfg_file.exists():
        old = json.loads(cfg_file.read_text())
        diff = {k: (old.get(k), v) for k, v in identity.items() if old.get(k) != v}
        if diff:
            raise SystemExit(
                f"{out} holds a sweep with other arguments {diff} (old, new); use another --out"
            )
    cfg_file.write_text(json.dumps({**identity, "argv": sys.argv[1:] if argv is None else argv}))

    from pursuit_env.city import load_city

    names = load_city(args.city).landmark_names
    if args.chaser_start is not None and args.chaser_start not in names:
        raise SystemExit(f"unknown --chaser-start {args.chaser_start!r}; landmarks: {names}")
    bank_file = None
    if args.path_bank is not None:
        from planners.agents import ensure_path_bank_file

        bank_file = ensure_path_bank_file(
            out / f"path_bank_M{args.path_bank}_T{args.T}.npz",
            args.city,
            args.T,
            args.path_bank,
            args.seed,
            backend=args.rrt_backend,
        )
    rows_file = out / "rows.jsonl"
    _drop_stale_rows(rows_file, units_dir)
    log = JsonlLog(rows_file, key=lambda r: (r["K"], r["L"], r["restart"]))
    keys = [(K, L, r) for r in range(args.restarts) for K, L in pairs]
    todo: list[tuple[Any, ...]] = []
    for K, L, r in keys:
        f = units_dir / f"{unit_name(K, L, r)}.npz"
        if f.exists():
            if (K, L, r) not in log:  # killed between the rename and the row: restore the row
                u = load_unit(f)
                log.append(_row_from_unit(u, f.name))
            continue
        seed = unit_seed(args.seed, "restart", r)  # paired across budgets
        start = chaser_start_for(names, args.seed, r, args.chaser_start)
        step_bar = args.workers <= 1 and args.backend == "local" and sys.stderr.isatty()
        todo.append(
            (
                K,
                L,
                r,
                seed,
                start,
                level,
                args.T,
                args.city,
                args.alpha,
                str(f),
                step_bar,
                bank_file,
                args.rrt_backend,
            )
        )
    # restart-major order: the pairs of a restart finish together (plots are paired early)
    todo.sort(key=lambda u: (u[2], -u[0]))
    print(
        f"{len(keys) - len(todo)} of {len(keys)} units done; running {len(todo)} "
        f"(pairs {', '.join(f'{K}x{L}' for K, L in pairs)}, R={args.restarts}, T={args.T})",
        file=sys.stderr,
    )
    t0 = time.time()
    for _, row in run_units(sweep_unit, todo, args.workers, args.backend, desc="units"):
        log.append(row)
    summary = report(out, set(keys), args.logz_c, args.box_of, level)
    print_trends(summary)
    print(f"done in {time.time() - t0:.0f} s; figures and summary.json in {out}")
    return 0


def _row_from_unit(u: dict[str, Any], file: str) -> dict[str, Any]:
    meta = {k: u[k] for k in ("K", "L", "restart", "seed", "chaser_start", "level", "T", "alpha")}
    return {
        **{k: (v.item() if hasattr(v, "item") else v) for k, v in meta.items()},
        "runtime_s": float(u["runtime_s"]),
        "file": file,
        **{
            k: u[k].tolist()
            for k in ("log_zc", "log_zc_paper", "log_zr", "chaser_ess", "runner_ess")
        },
    }


if __name__ == "__main__":
    raise SystemExit(main())
