"""Sample-budget sweep (Section 7.3, Figs. 4 and 5 of the paper): how to split a fixed number
K*L of runner samples between chaser particles K and runner samples per particle L.

Design.  For every (K, L) pair (default: K*L = 2048 with L = 1, 4, 16, 64, 128, 256, 512, the
paper's seven pairs) and every restart r = 0..R-1, one *unit* rolls a chaser of level
``--chaser-level`` (default 2, the smartest chaser) through a whole episode of T steps with
``pursuit_env.evaluation.rollout``: detection is switched off and the runner stands still, so
the chaser plans all T steps (its moves never depend on the runner before a detection).
Restart r uses the same chaser start and the same agent seed for every (K, L): the budgets are
paired.  At each decision step t the unit records, from the agent's typed decision record
(``planners.agents.Decision``):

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

Output (all in ``out``): ``units/<K>x<L>-r<restart>.npz`` (one file per unit, written
atomically), ``rows.jsonl`` (one summary row per finished unit, appended as it finishes),
``config.json``, ``fig4_logz_ess.png`` (top: log Z^R_t left, log Z^C_t right, averaged over
restarts as in the paper; bottom: fractional ESS of the runner (left) and chaser (right)
weights; one line per (K, L)), ``fig5_boxplots.png`` (box plots per time step of the runner
(left) and chaser particle (right) log weights, one row per (K, L)) and ``summary.json``
(per-step means and trend statistics: least-squares slopes over t with 95% intervals from the
spread of per-restart slopes, to compare with the paper's trends: log Z^C falls over time,
log Z^R is flat, the chaser's ESS rises).  A trend is "flat" where its interval holds 0 or
where the slope and both bounds lie within floating-point noise of 0 (1e-9 of the data's
largest magnitude over the run: :func:`planners.experiments.stats.trend`).

Resume.  Re-running with the same ``out`` skips every unit whose file exists; a unit whose
file is missing is (re)computed.  ``restarts`` and ``pairs`` may grow between runs; the
arguments that change results (seed, T, level, city, chaser start, path bank and the planner
options alpha, inner_M, rrt_backend) may not, once a unit finished.

Cost.  A level-2 unit plans K + 2 K L RRT paths per step (K chaser plans, K L runner paths,
K L imagined naive chasers); measured unit times are in ``results/README.md``.  Use
``workers`` (one process per unit) or ``backend="ray"`` on a cluster.

``scripts/budget_sweep.py`` is its command line; from Python::

    from planners.experiments.budget_sweep import SweepConfig, run_budget_sweep
    summary = run_budget_sweep(SweepConfig(out="out/sweep", pairs=((8, 2), (4, 4)), T=6))
    # planner options (alpha, inner_M, rrt_backend): planner=PlannerOptions(alpha=0.5)
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planners.experiments.options import PlannerOptions, check_count, check_one_of
from planners.experiments.parallel import run_units, unit_seed
from planners.experiments.stats import nanmean as _nanmean
from planners.experiments.stats import trend
from planners.experiments.storage import (
    JsonlLog,
    atomic_write_json,
    check_run_config,
    npz_complete,
    save_npz_atomic,
    write_run_config,
)
from pursuit_env.config import DEFAULT_MAX_CYCLES

__all__ = [
    "DEFAULT_LS",
    "SweepConfig",
    "run_budget_sweep",
    "default_pairs",
    "step_record",
    "sweep_unit",
    "load_unit",
    "aggregate",
    "report",
]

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
def default_pairs(budget: int) -> list[tuple[int, int]]:
    """The paper's L values with K = budget / L (those that divide the budget)."""
    pairs = [(budget // L, L) for L in DEFAULT_LS if budget >= L and budget % L == 0]
    if not pairs:
        raise ValueError(f"no default (K, L) pairs for budget {budget}; give the pairs")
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
def step_record(decision: Any) -> dict[str, Any]:
    """What one decision step contributes, read from a level >= 1 chaser's typed record
    (``planners.agents.Decision``: log Z and ESS per level, the core's SMC step)."""
    step = decision.step
    runners = step.proposed.runners
    L = runners.log_weights.shape[1]
    log_zc, log_zr = decision.log_z[:2]  # the chaser's and its runner samples' levels
    chaser_ess, runner_ess = decision.fractional_ess[:2]
    return {
        "t": int(decision.t),
        "log_zc": float(log_zc),
        "log_zc_paper": float(log_zc) + math.log(L),  # sum over l, without 1/L
        "log_zr": float(log_zr),
        "chaser_ess": float(chaser_ess),
        "runner_ess": float(runner_ess),
        "particle_log_weights": np.asarray(step.log_weights, dtype=np.float64),
        "runner_log_weights": runners.log_weights.astype(np.float32),
        "visible_steps": np.asarray(step.proposed.visible_steps).astype(np.int16),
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
    inner_M: int = 1,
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
        inner_M=inner_M,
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
        rec = step_record(policy.decision)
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


def load_unit(path: Path) -> dict[str, Any]:
    with np.load(path) as z:
        out = {k: z[k] for k in z.files if k != "meta"}
        out.update(json.loads(str(z["meta"])))
    return out


# -- aggregation -------------------------------------------------------------------------------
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
        raise FileNotFoundError(f"no finished units in {out / 'units'}")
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
    atomic_write_json(out / "summary.json", summary, indent=1)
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
@dataclass(frozen=True)
class SweepConfig:
    """Arguments of a budget sweep (the options of ``scripts/budget_sweep.py``); ``pairs``
    None means :func:`default_pairs` of ``budget``.  ``planner`` holds the chaser's planner
    options (:class:`~planners.experiments.options.PlannerOptions`: ``alpha``, ``inner_M``,
    ``rrt_backend``; its ``K`` and ``L`` come from the pairs, and the sweep has no acting
    runner).  Invalid values raise ``ValueError``."""

    out: Path
    budget: int = 2048
    pairs: tuple[tuple[int, int], ...] | None = None
    restarts: int = 10
    T: int = DEFAULT_MAX_CYCLES
    chaser_level: int | str = 2
    chaser_start: str | None = None
    city: str = "bremen"
    seed: int = 0
    workers: int = 1
    backend: str = "local"
    logz_c: str = "mean"
    box_of: str = "weights"
    path_bank: int | None = None
    planner: PlannerOptions = field(default_factory=PlannerOptions)

    def __post_init__(self) -> None:
        from planners.agents import parse_level

        set_ = object.__setattr__
        set_(self, "out", Path(self.out))
        if not isinstance(self.planner, PlannerOptions):
            raise ValueError(f"planner must be a PlannerOptions, got {self.planner!r}")
        self.planner.check_unused(
            "the budget sweep",
            ("K", "L", "runner_candidates", "M"),
            "K and L come from the pairs; no acting runner",
        )
        for name in ("budget", "restarts", "T", "workers"):
            check_count(name, getattr(self, name))
        if self.pairs is not None:
            pairs = tuple((int(k), int(l_)) for k, l_ in self.pairs)
            if not pairs or min(min(p) for p in pairs) < 1:
                raise ValueError(f"pairs must be (K, L) with K, L >= 1, got {self.pairs!r}")
            set_(self, "pairs", pairs)
        level = parse_level("chaser", self.chaser_level)
        if level < 1:
            raise ValueError("the chaser level must be >= 1 (a naive chaser has no weights)")
        set_(self, "chaser_level", level)
        for name, allowed in (
            ("backend", ("local", "ray")),
            ("logz_c", ("mean", "paper")),
            ("box_of", ("weights", "restarts")),
        ):
            check_one_of(name, getattr(self, name), allowed)
        if self.path_bank is not None:
            check_count("path_bank", self.path_bank)

    @property
    def level(self) -> int:
        return int(self.chaser_level)

    def pair_list(self) -> list[tuple[int, int]]:
        return list(self.pairs) if self.pairs is not None else default_pairs(self.budget)

    def identity(self) -> dict[str, Any]:
        """The arguments that change what a unit computes: a resumed run must keep them (the
        run's ``config.json``; a folder made before ``rrt_backend`` and ``inner_M`` were
        recorded resumes at their defaults)."""
        return {
            "seed": self.seed,
            "T": self.T,
            "chaser_level": self.level,
            "city": self.city,
            "chaser_start": self.chaser_start,
            "alpha": self.planner.alpha,
            "path_bank": self.path_bank,
            "rrt_backend": self.planner.rrt_backend,
            "inner_M": self.planner.inner_M,
        }


def replot(out: str | Path, logz_c: str = "mean", box_of: str = "weights") -> dict[str, Any]:
    """Re-plot and re-summarise every unit saved in ``out`` (computes nothing)."""
    out = Path(out)
    cfg_file = out / "config.json"
    cfg = json.loads(cfg_file.read_text()) if cfg_file.exists() else {}
    return report(out, None, logz_c, box_of, int(cfg.get("chaser_level", 2)))


def run_budget_sweep(
    args: SweepConfig, argv: list[str] | None = None, step_bars: bool | None = None
) -> dict[str, Any]:
    """Run (or resume) the sweep in ``args.out``; returns the summary.

    ``argv`` (the command line, if any) is kept in ``config.json``; ``step_bars`` shows a
    progress bar per decision step (default: when running in-process on a terminal).
    Nothing is written before the arguments and the city check out.
    """
    from pursuit_env.city import load_city

    out: Path = args.out
    pairs = args.pair_list()
    if args.pairs is not None and len({K * L for K, L in pairs}) > 1:
        print(f"note: the pairs' budgets K*L differ: {[K * L for K, L in pairs]}", file=sys.stderr)
    names = load_city(args.city).landmark_names
    if args.chaser_start is not None and args.chaser_start not in names:
        raise ValueError(
            f"unknown chaser start {args.chaser_start!r}; landmarks: {', '.join(names)}"
        )
    units_dir = out / "units"
    identity = args.identity()
    started = units_dir.is_dir() and any(units_dir.glob("*.npz"))
    defaults = PlannerOptions().as_dict()
    check_run_config(out, identity, ignore=("argv",), started=started, defaults=defaults)
    units_dir.mkdir(parents=True, exist_ok=True)
    write_run_config(out, {**identity, "argv": argv})
    bank_file = None
    if args.path_bank is not None:
        from planners.agents import ensure_path_bank_file

        bank_file = ensure_path_bank_file(
            out / f"path_bank_M{args.path_bank}_T{args.T}.npz",
            args.city,
            args.T,
            args.path_bank,
            args.seed,
            backend=args.planner.rrt_backend,  # type: ignore[arg-type]
        )
    log = JsonlLog(out / "rows.jsonl", key=lambda r: (r["K"], r["L"], r["restart"]))
    for f in sorted(units_dir.glob("*.npz")):
        npz_complete(f)  # a damaged (half-written, truncated) unit file is deleted: redone
    log.retain(lambda row: (units_dir / row["file"]).exists())  # recomputed, re-appended
    keys = [(K, L, r) for r in range(args.restarts) for K, L in pairs]
    if step_bars is None:
        step_bars = args.workers <= 1 and args.backend == "local" and sys.stderr.isatty()
    todo: list[tuple[Any, ...]] = []
    for K, L, r in keys:
        f = units_dir / f"{unit_name(K, L, r)}.npz"
        if f.exists():
            if (K, L, r) not in log:  # killed between the rename and the row: restore the row
                log.append(_row_from_unit(load_unit(f), f.name))
            continue
        seed = unit_seed(args.seed, "restart", r)  # paired across budgets
        start = chaser_start_for(names, args.seed, r, args.chaser_start)
        todo.append(
            (
                K,
                L,
                r,
                seed,
                start,
                args.level,
                args.T,
                args.city,
                args.planner.alpha,
                str(f),
                step_bars,
                bank_file,
                args.planner.rrt_backend,
                args.planner.inner_M,
            )
        )
    # restart-major order: the pairs of a restart finish together (plots are paired early)
    todo.sort(key=lambda u: (u[2], -u[0]))
    print(
        f"{len(keys) - len(todo)} of {len(keys)} units done; running {len(todo)} "
        f"(pairs {', '.join(f'{K}x{L}' for K, L in pairs)}, R={args.restarts}, T={args.T})",
        file=sys.stderr,
    )
    for _, row in run_units(sweep_unit, todo, args.workers, args.backend, desc="units"):
        log.append(row)
    return report(out, set(keys), args.logz_c, args.box_of, args.level)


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
