"""Path-density heat maps of the nested models (Fig. 2 of the paper, Section 7.1).

Panels (start and goal are the landmarks ``--start`` and ``--goal``; "fixed" means known to
both agents, as in the paper's Fig. 2 a-c):

(a) **naive chaser** (innermost model, level 0): ``--samples`` RRT plans from the start to the
    fixed goal, unweighted.
(b) **runner** (middlemost model, level 1): ``--samples`` runner paths in the opposite
    direction (goal -> start), each weighted ``exp(-alpha T_vis^R)`` against one imagined
    naive chaser that goes start -> goal, the chaser's position fixed at its start; the paths
    are *importance-resampled* by these weights (systematic resampling, ``--samples`` draws).
(c) **chaser** (outermost model, level 2) at ``(K, L)``: K chaser plans start -> goal, each
    weighted by L level-1 runner samples going goal -> start; ``--batches`` independent
    batches, each resampled K times by the particle weights.
(d), (e) a **smartest chaser after t >= 3 steps** (``t``; the script's ``--decision-step``),
    only the starts conditioned (the chaser starts at the start, its model knows the runner
    starts at the goal; goals are Uniform(landmarks)): the agent plays ``t`` steps (detection
    off, runner standing still), then at step ``t`` ONE particle k is drawn in proportion to
    its weight; (d) shows the density of its L imagined naive-chaser futures (weight 1 each),
    (e) of its L runner paths weighted by their runner weights ``w^R``.

Density: every path is cut into points half a grid cell apart, each carrying the path's weight
times the length it stands for, accumulated on a ``--grid`` x ``--grid`` histogram over the
map, smoothed with a Gaussian of ``--smooth`` cells; log colour scale.  Buildings are drawn on
top; starts are circled in red (solid), goals in red (dashed).

Output (``--out``): ``fig2_heatmaps.png`` (all panels), ``fig2<panel>_<name>.png`` (each panel
alone), ``panels/<panel>.npz`` (the density and the paths, written as each panel finishes) and
``config.json``.  Re-running with the same arguments re-uses finished panels (resume).

``scripts/heatmaps.py`` is its command line; from Python::

    from planners.experiments.heatmaps import HeatmapConfig, run_heatmaps
    from planners.experiments.options import PlannerOptions
    run_heatmaps(HeatmapConfig(out="out/hm", planner=PlannerOptions(K=16, L=4), samples=256))
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planners.experiments.options import OptionError, PlannerOptions, check_count
from planners.experiments.parallel import unit_seed
from planners.experiments.storage import atomic_write_bytes, check_run_config, write_run_config
from pursuit_env.config import DEFAULT_MAX_CYCLES

__all__ = ["PANELS", "HeatmapConfig", "run_heatmaps", "path_points", "density"]

PANELS = {
    "a": "naive_chaser",
    "b": "runner",
    "c": "chaser",
    "d": "particle_naive_chasers",
    "e": "particle_runners",
}
IDENTITY = (
    "start",
    "goal",
    "K",
    "L",
    "T",
    "samples",
    "batches",
    "t",
    "seed",
    "city",
    "alpha",
    "grid",
    "smooth",
    "inner_M",
    "rrt_backend",
)
"""The arguments that change the panels, the keys of the run's ``config.json`` (``K``, ``L``,
``alpha``, ``inner_M`` and ``rrt_backend`` are the planner options'; a folder made before
``inner_M`` and ``rrt_backend`` were recorded resumes at their defaults)."""


# -- density ---------------------------------------------------------------------------------
def path_points(
    paths: np.ndarray, weights: np.ndarray, spacing: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points along polylines ``(N, H, 2)`` at most ``spacing`` apart, with weights
    ``weight * length represented`` (standing still contributes nothing)."""
    a = paths[:, :-1].reshape(-1, 2)
    b = paths[:, 1:].reshape(-1, 2)
    w = np.repeat(np.asarray(weights, dtype=np.float64), paths.shape[1] - 1)
    seg = np.hypot(*(b - a).T)
    moving = seg > 1e-12
    a, b, w, seg = a[moving], b[moving], w[moving], seg[moving]
    n = np.maximum(1, np.ceil(seg / spacing).astype(np.int64))
    idx = np.repeat(np.arange(len(seg)), n)
    first = np.repeat(np.cumsum(n) - n, n)
    frac = (np.arange(len(idx)) - first + 0.5) / n[idx]
    pts = a[idx] + frac[:, None] * (b[idx] - a[idx])
    return pts, (w * seg / n)[idx]


def density(
    paths: np.ndarray,
    weights: np.ndarray | None,
    bounds: tuple[float, float, float, float],
    grid: int,
    smooth: float,
) -> np.ndarray:
    """Weighted path-length density on a ``grid x grid`` histogram (``[ix, iy]``), normalised to
    sum 1 (all zeros when no path moves)."""
    x0, y0, x1, y1 = bounds
    if weights is None:
        weights = np.ones(len(paths))
    spacing = 0.5 * min(x1 - x0, y1 - y0) / grid
    pts, w = path_points(np.asarray(paths, dtype=np.float64), weights, spacing)
    h, _, _ = np.histogram2d(pts[:, 0], pts[:, 1], bins=grid, range=[[x0, x1], [y0, y1]], weights=w)
    if smooth > 0:
        r = max(1, int(math.ceil(3 * smooth)))
        k = np.exp(-0.5 * (np.arange(-r, r + 1) / smooth) ** 2)
        k /= k.sum()
        h = np.apply_along_axis(np.convolve, 0, h, k, mode="same")
        h = np.apply_along_axis(np.convolve, 1, h, k, mode="same")
    total = h.sum()
    return h / total if total > 0 else h


# -- the panels --------------------------------------------------------------------------------
def _model(args: HeatmapConfig, **options: Any) -> Any:
    """The level-2 chaser of the panels (its models draw every sample); ``options`` are added
    agent options."""
    from planners import make_agent

    return make_agent(
        "chaser", 2, city=args.city, max_cycles=args.T, **args.planner.chaser_kwargs(), **options
    )


def panel_a(args: HeatmapConfig, agent: Any, rng: np.random.Generator) -> dict[str, Any]:
    from planners.models import Situation

    city = agent.city
    s, g = city.landmark(args.start), city.landmark(args.goal)
    sit = Situation(0, s[None], chaser_goal=g)
    paths = agent.model.naive_chaser(sit, args.samples, rng).paths
    return {
        "paths": paths,
        "weights": np.ones(len(paths)),
        "title": f"(a) naive chaser {args.start}→{args.goal}: {len(paths)} RRT paths",
        "starts": [args.start],
        "goals": [args.goal],
    }


def _fixed_situation(args: HeatmapConfig, city: Any) -> Any:
    """Fig. 2 a-c: chaser start -> goal, runner goal -> start, both known to both agents."""
    from planners.models import Situation

    s, g = city.landmark(args.start), city.landmark(args.goal)
    return Situation(0, s[None], runner_start=g, runner_goal=s, chaser_goal=g)


def panel_b(args: HeatmapConfig, agent: Any, rng: np.random.Generator) -> dict[str, Any]:
    from planners.inference import ess, systematic_resample

    r = agent.model.runner(_fixed_situation(args, agent.city), 1, args.samples, rng)
    idx = systematic_resample(r.log_weights, args.samples, rng)
    counts = np.bincount(idx, minlength=len(r.paths)).astype(np.float64)
    return {
        "paths": r.paths,
        "weights": counts,
        "log_weights": r.log_weights,
        "title": (
            f"(b) level-1 runner {args.goal}→{args.start}: {args.samples} paths\n"
            f"importance-resampled by exp(-α T_vis) (ESS {ess(r.log_weights):.0f})"
        ),
        "starts": [args.goal, args.start],
        "goals": [args.start],
    }


def panel_c(args: HeatmapConfig, agent: Any, rng: np.random.Generator, bar: Any) -> dict[str, Any]:
    from planners.inference import ess, systematic_resample

    sit = _fixed_situation(args, agent.city)
    paths, weights, esss = [], [], []
    for _ in range(args.batches):
        c = agent.model.chaser(sit, 2, args.planner.K, args.planner.L, rng)
        idx = systematic_resample(c.log_weights, args.planner.K, rng)
        paths.append(c.paths)
        weights.append(np.bincount(idx, minlength=args.planner.K).astype(np.float64))
        esss.append(ess(c.log_weights))
        bar.update(1)
    return {
        "paths": np.concatenate(paths),
        "weights": np.concatenate(weights),
        "title": (
            f"(c) level-2 chaser {args.start}→{args.goal}, (K, L) = ({args.planner.K}, {args.planner.L}):\n"
            f"{args.batches}×{args.planner.K} plans resampled by particle weight "
            f"(mean ESS {np.mean(esss):.0f}/{args.planner.K})"
        ),
        "starts": [args.start, args.goal],
        "goals": [args.goal],
    }


def _env(args: HeatmapConfig) -> Any:
    from pursuit_env import pursuit_v0

    return pursuit_v0.parallel_env(city=args.city, max_cycles=args.T, detection=False)


def panels_de(
    args: HeatmapConfig, rng: np.random.Generator, seed: int, bar: Any
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Play ``t`` steps of a smartest chaser, then draw one particle at step ``t``."""
    from planners.inference import multinomial_resample
    from pursuit_env.evaluation import CHASER, StandStill, run_episode

    agent = _model(args, runner_start=args.goal)
    env = _env(args)
    options = {"chaser_start": args.start, "runner_start": args.goal, "runner_goal": args.start}

    def stop_after_decision_t(_env: Any, _obs: Any, infos: Any) -> bool:
        if infos[CHASER]["step"] > 0:
            bar.update(1)
        return bool(infos[CHASER]["step"] > args.t)  # the agent has decided at step t

    res = run_episode(env, agent, StandStill(), seed, options, on_step=stop_after_decision_t)
    env.close()
    past = res.chaser.positions[: args.t + 1]
    d = agent.decision
    assert d is not None and d.t == args.t
    particle_log_weights = d.step.log_weights
    samples = d.step.proposed.runners  # (K, L) runner samples of the K weighted plans
    k = int(multinomial_resample(particle_log_weights, 1, rng)[0])
    t = args.t
    own = samples.imagined_chasers[k]  # (L, M, T+1, 2): each runner sample's imagined chasers
    imagined = np.asarray(own.reshape(-1, *own.shape[2:]))[:, t:]  # futures from x_t
    runners = np.asarray(samples.paths[k])
    r_logw = np.asarray(samples.log_weights[k], dtype=np.float64)
    from planners.inference import ess, normalized_weights

    common = {"past": np.asarray(past), "k": k, "particle_log_weights": particle_log_weights}
    pd = {
        **common,
        "paths": imagined,
        "weights": np.ones(len(imagined)),
        "title": (
            f"(d) t = {t}, one particle k drawn by weight:\n"
            f"its L = {args.planner.L} imagined naive-chaser futures (weight 1)"
        ),
        "starts": [args.start],
        "goals": [],
    }
    pe = {
        **common,
        "paths": runners,
        "weights": normalized_weights(r_logw) * len(r_logw),
        "log_weights": r_logw,
        "title": (
            f"(e) t = {t}, the same particle: its L = {args.planner.L} runner paths\n"
            f"from {args.goal}, weighted by w^R (ESS {ess(r_logw):.1f})"
        ),
        "starts": [args.start, args.goal],
        "goals": [],
    }
    return pd, pe


# -- drawing -----------------------------------------------------------------------------------
def draw_panel(ax: Any, city: Any, dens: np.ndarray, panel: dict[str, Any]) -> None:
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Polygon as MplPolygon

    x0, y0, x1, y1 = city.bounds
    top = float(dens.max())
    if top > 0:
        masked = np.ma.masked_less_equal(dens.T, top * 1e-4)
        ax.imshow(
            masked,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap="inferno",
            norm=LogNorm(vmin=top * 1e-4, vmax=top),
            interpolation="nearest",
            zorder=1,
        )
    ax.set_facecolor("black")
    for b in city.buildings:
        ax.add_patch(
            MplPolygon(
                np.asarray(b.exterior.coords),
                closed=True,
                fc="#8a8f99",
                ec="#5c6068",
                lw=0.5,
                zorder=3,
            )
        )
    for name, (x, y) in city.landmarks.items():
        ax.plot(x, y, "o", ms=2.5, color="white", zorder=4)
        ax.text(x + 0.012, y + 0.012, name, color="white", fontsize=7, zorder=4)
    if "past" in panel:
        p = panel["past"]
        ax.plot(p[:, 0], p[:, 1], "--", color="#4aa3ff", lw=1.5, zorder=5, label="chaser's past")
        ax.plot(p[-1, 0], p[-1, 1], "^", color="#4aa3ff", ms=7, zorder=6)
    for name in panel["starts"]:
        x, y = city.landmarks[name]
        ax.plot(x, y, "o", ms=14, mfc="none", mec="red", mew=2.0, zorder=6)
    for name in panel["goals"]:
        x, y = city.landmarks[name]
        ax.plot(x, y, "o", ms=14, mfc="none", mec="red", mew=1.2, ls="none", zorder=6)
        ax.plot(x, y, "x", ms=6, color="red", mew=1.5, zorder=6)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(panel["title"], fontsize=9)


def _legend_text(args: HeatmapConfig) -> str:
    return "\n".join(
        [
            f"chaser start {args.start}, goal {args.goal}",
            f"runner (a-c) {args.goal} -> {args.start}",
            f"runner start (d-e) {args.goal}, goals free",
            f"(K, L) = ({args.planner.K}, {args.planner.L}), T = {args.T}",
            f"paths (a, b): {args.samples}",
            f"batches (c): {args.batches}",
            f"step (d, e): t = {args.t}",
            f"alpha = {args.planner.alpha}, seed = {args.seed}",
            f"grid {args.grid}^2, smoothing {args.smooth} cells",
        ]
    )


# -- the run -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class HeatmapConfig:
    """Arguments of the heat maps (the options of ``scripts/heatmaps.py``)."""

    out: Path
    start: str = "J"
    goal: str = "B"
    T: int = DEFAULT_MAX_CYCLES
    samples: int = 2048
    batches: int = 4
    t: int = 3
    panels: tuple[str, ...] = tuple(sorted(PANELS))
    grid: int = 200
    smooth: float = 1.0
    city: str = "bremen"
    seed: int = 0
    planner: PlannerOptions = field(default_factory=PlannerOptions)

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        object.__setattr__(self, "panels", tuple(self.panels))
        if not isinstance(self.planner, PlannerOptions):
            raise ValueError(f"planner must be a PlannerOptions, got {self.planner!r}")
        self.planner.check_unused(
            "the heat maps", ("runner_candidates", "M"), "their models have no acting runner"
        )
        for name in ("T", "samples", "batches", "grid"):
            check_count(name, getattr(self, name))
        if not 0 <= self.t < self.T:
            raise ValueError(f"t must be in [0, T) = [0, {self.T}), got {self.t}")
        if self.start == self.goal:
            raise ValueError("start and goal must differ")
        bad = sorted(set(self.panels) - set(PANELS))
        if bad or not self.panels:
            raise ValueError(f"panels must be among {sorted(PANELS)}, got {list(self.panels)}")
        if not self.smooth >= 0:
            raise OptionError("smooth", ">= 0", self.smooth)


def _save_panel(path: Path, panel: dict[str, Any], dens: np.ndarray) -> None:
    meta = {k: v for k, v in panel.items() if not isinstance(v, np.ndarray)}
    arrays: dict[str, Any] = {"density": dens, "meta": json.dumps(meta)}
    arrays |= {k: v for k, v in panel.items() if isinstance(v, np.ndarray)}
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def _load_panel(path: Path) -> tuple[dict[str, Any], np.ndarray]:
    with np.load(path) as z:
        panel = {k: z[k] for k in z.files if k not in ("density", "meta")}
        panel.update(json.loads(str(z["meta"])))
        return panel, z["density"]


def run_heatmaps(args: HeatmapConfig) -> list[Path]:
    """Compute (or re-use) the panels in ``args.out`` and draw the figures; returns the PNGs.

    Nothing is written before the arguments and the landmarks check out; an old
    ``config.json`` locks the folder only once a panel of its run finished.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    from pursuit_env.city import load_city

    city = load_city(args.city)
    for name in (args.start, args.goal):
        if name not in city.landmark_names:
            raise ValueError(
                f"unknown landmark {name!r}; {city.name} has {', '.join(city.landmark_names)}"
            )
    out: Path = args.out
    options = args.planner.as_dict()
    identity = {k: options[k] if k in options else getattr(args, k) for k in IDENTITY}
    started = any((out / "panels").glob("*.npz")) if (out / "panels").is_dir() else False
    check_run_config(out, identity, started=started, defaults=PlannerOptions().as_dict())
    (out / "panels").mkdir(parents=True, exist_ok=True)
    write_run_config(out, identity)

    wanted = sorted(set(args.panels) | ({"d", "e"} if {"d", "e"} & set(args.panels) else set()))
    todo = [p for p in wanted if not (out / "panels" / f"{p}.npz").exists()]
    work = {"a": 1, "b": 1, "c": args.batches, "d": args.t + 1, "e": 0}
    bar = tqdm(total=sum(work[p] for p in todo), desc="heat maps", dynamic_ncols=True)
    agent = _model(args) if {"a", "b", "c"} & set(todo) else None
    done: dict[str, tuple[dict[str, Any], np.ndarray]] = {}
    t0 = time.perf_counter()

    def finish(p: str, panel: dict[str, Any]) -> None:
        dens = density(panel["paths"], panel["weights"], city.bounds, args.grid, args.smooth)
        _save_panel(out / "panels" / f"{p}.npz", panel, dens)
        done[p] = (panel, dens)

    for p in wanted:
        f = out / "panels" / f"{p}.npz"
        if f.exists():
            done[p] = _load_panel(f)
            continue
        if p in done:
            continue
        rng = np.random.default_rng(unit_seed(args.seed, "panel", p))
        if p == "a":
            finish(p, panel_a(args, agent, rng))
            bar.update(1)
        elif p == "b":
            finish(p, panel_b(args, agent, rng))
            bar.update(1)
        elif p == "c":
            finish(p, panel_c(args, agent, rng, bar))
        else:  # d and e come from one particle
            pd, pe = panels_de(args, rng, unit_seed(args.seed, "episode", "de"), bar)
            finish("d", pd)
            finish("e", pe)
        bar.set_postfix_str(f"panel {p} done")
    bar.close()
    if agent is not None:
        agent.close()

    shown = [p for p in sorted(PANELS) if p in args.panels]
    for p in shown:
        fig, ax = plt.subplots(figsize=(5.2, 5.6), layout="constrained")
        draw_panel(ax, city, done[p][1], done[p][0])
        fig.savefig(out / f"fig2{p}_{PANELS[p]}.png", dpi=130)
        plt.close(fig)
    ncol = min(3, len(shown))
    nrow = math.ceil(len(shown) / ncol)
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(4.8 * ncol, 5.4 * nrow), squeeze=False, layout="constrained"
    )
    for ax, p in zip(axes.flat, shown, strict=False):
        draw_panel(ax, city, done[p][1], done[p][0])
    for ax in list(axes.flat)[len(shown) :]:
        ax.set_axis_off()
        ax.text(0.02, 0.5, _legend_text(args), fontsize=9, va="center", family="monospace")
    fig.suptitle(
        "Path densities of the nested models (log colour scale; red circles: starts, "
        "red crosses: goals)",
        fontsize=11,
    )
    fig.savefig(out / "fig2_heatmaps.png", dpi=120)
    plt.close(fig)
    print(
        f"panels {', '.join(shown)} in {out / 'fig2_heatmaps.png'} "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    return [out / "fig2_heatmaps.png", *(out / f"fig2{p}_{PANELS[p]}.png" for p in shown)]
