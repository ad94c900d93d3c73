"""Detection tournament: every chaser level against every runner level, paired restarts.

Two protocols:

``protocol="general"`` (default)
    Restart ``i`` draws the chaser's start and the runner's start and goal (distinct landmarks)
    from the run's seed; every scenario uses the same draws and agent seeds (paired design), so
    scenarios differ only by the agents.  T = 28, belief gaze.

``protocol="paper"``
    The scenario of the paper's original code: the chaser starts at I and knows the runner
    starts at E; the runner goes E -> I along ONE fixed path per runner type, drawn once per
    ``runner_path_seeds`` seed and recorded; restarts vary only the chaser.  T = 15, a 40 deg
    cone, scored with both gaze rules (``oracle``: the original's ground-truth gaze; ``belief``).

How an episode is computed.  Before detection the chaser never observes the runner, and these
runners plan once from the chaser's start, so neither trajectory depends on the other: the
script rolls each chaser restart and each runner path out once (detection off) and scores every
pairing with the env's own detection rule (``pursuit_env.evaluation.first_detection``); the
tests check this against direct env episodes.  A runner that leaves its plan (a float32 action
stopped at a corner) re-plans from what it saw of the chaser, which stood still in its rollout:
each runner rollout records its decision steps (:func:`runner_replan_step`), and a pairing whose
runner decided again before its scored detection is played (:func:`pairing_unit`, the two
rollouts' agents with their seeds; rows ``mode="played-pairing"``), so every row is the
episode's own outcome.  ``direct=True`` plays real env episodes instead (needed for learned
runners that react to the chaser).

Output (all in ``out``): ``episodes.jsonl`` (one row per episode, appended as it finishes),
``rollouts/*.npz`` (trajectories), ``summary.json`` and ``summary.md`` (detection rates with
95% Wilson intervals, exact McNemar tests between scenarios, per-path tables).  Re-running with
the same arguments resumes: finished rollouts and episodes are neither lost nor run twice.

``scripts/tournament.py`` is its command line; from Python::

    from planners.experiments.tournament import TournamentConfig, run_tournament
    from planners.experiments.options import PlannerOptions
    config = TournamentConfig(out="out/t", restarts=5, planner=PlannerOptions(K=16, L=4))
    summary = run_tournament(config)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import ExperimentConfigError
from planners.experiments.options import (
    AgentSpec,
    OptionError,
    PlannerOptions,
    build_agent,
    check_count,
    check_number,
    check_one_of,
)
from planners.experiments.parallel import run_units, unit_seed
from planners.experiments.stats import mcnemar_exact, wilson_interval
from planners.experiments.storage import (
    JsonlLog,
    atomic_write_json,
    atomic_write_text,
    check_run_config,
    npz_complete,
    project_commit,
    save_npz_atomic,
    write_run_config,
)
from pursuit_env.config import DEFAULT_FOV_DEG, DEFAULT_MAX_CYCLES

__all__ = [
    "PAPER",
    "CONFIG_KEYS",
    "ROW_OPTIONS",
    "GAZE_RULES",
    "ADDED_KEY_DEFAULTS",
    "TOURNAMENT_KINDS",
    "TournamentConfig",
    "AgentSpec",
    "run_tournament",
    "summarize",
    "summary_markdown",
    "restart_draw",
    "rollout_unit",
    "direct_unit",
    "pairing_unit",
]

PAPER: dict[str, Any] = {
    "chaser_start": "I",
    "runner_start": "E",
    "runner_goal": "I",
    "T": 15,
    "fov_deg": 40.0,
}


# -- agents --------------------------------------------------------------------------------------
TOURNAMENT_KINDS = ("planner", "named", "ppo", "ppo-sample")
"""The agent specs a tournament plays (:class:`~planners.experiments.options.AgentSpec`)."""


def build_policy(spec: AgentSpec, city: Any, options: dict[str, Any], max_cycles: int) -> Any:
    """The agent of ``spec``: a planner level built with ``options``, the env's random or
    scripted agent, or a saved SB3 model (``ppo:`` its mean action, ``ppo-sample:`` actions
    sampled from the policy, seeded by ``reset()``)."""
    return build_agent(spec, city, options, max_cycles=max_cycles)


# -- units of work (top level: picklable for process pools and Ray) -------------------------------
def rollout_unit(
    role: str,
    spec: str,
    key: str,
    seed: int,
    options: dict[str, Any],
    agent_opts: dict[str, Any],
    env_kwargs: dict[str, Any],
    out_file: str,
) -> dict[str, Any]:
    """Roll one agent out (detection off) and save its trajectory to ``out_file`` (npz)."""
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import rollout

    horizon = env_kwargs["max_cycles"]
    policy = build_policy(AgentSpec(role, spec), env_kwargs["city"], agent_opts, horizon)

    def record(p: Any) -> dict[str, Any]:
        # the last decision's record (planners.agents.Decision); NaN for a policy without one.
        # A chaser's levels are (its plans, their runner samples, ...), a runner's (its
        # candidates, ...): the outermost chaser and runner levels of the decision
        d = getattr(p, "decision", None)
        rec = {"log_z_chaser": math.nan, "log_z_runner": math.nan, "fractional_ess": math.nan}
        rec["decision_t"] = -1 if d is None else int(d.t)  # the step of the last decision
        if d is not None:
            rec["fractional_ess"] = d.fractional_ess[0]
            rec[f"log_z_{d.role}"] = d.log_z[0]
            if d.role == "chaser":
                rec["log_z_runner"] = d.log_z[1]
        return rec

    traj = rollout(
        lambda **kw: pursuit_v0.parallel_env(**env_kwargs, **kw),
        policy,
        role,
        seed,
        options,
        record,
    )
    if hasattr(policy, "close"):
        policy.close()
    arrays: dict[str, Any] = {
        "positions": traj.positions,
        "gazes": traj.gazes,
        "runtime_s": traj.runtime_s,
    }
    arrays |= {
        k: np.array([s[k] for s in traj.steps])
        for k in ("log_z_chaser", "log_z_runner", "fractional_ess", "decision_t")
    }
    save_npz_atomic(out_file, **arrays)  # a rollout file is either complete or absent
    return {"file": out_file, "runtime_s": traj.runtime_s}


def _play(
    chaser: str,
    runner: str,
    seed: int | tuple[int, int],
    options: dict[str, Any],
    chaser_opts: dict[str, Any],
    runner_opts: dict[str, Any],
    env_kwargs: dict[str, Any],
) -> Any:
    """One env episode of the two agents built from their specs and options (``seed``: see
    :func:`pursuit_env.evaluation.run_episode`); the policies are closed whatever happens."""
    from pursuit_env import pursuit_v0
    from pursuit_env.evaluation import run_episode

    city, horizon = env_kwargs["city"], env_kwargs["max_cycles"]
    policies: list[Any] = []
    try:
        c = build_policy(AgentSpec("chaser", chaser), city, chaser_opts, horizon)
        policies.append(c)
        r = build_policy(AgentSpec("runner", runner), city, runner_opts, horizon)
        policies.append(r)
        return run_episode(pursuit_v0.parallel_env(**env_kwargs), c, r, seed, options)
    finally:
        for p in policies:
            if hasattr(p, "close"):
                p.close()


def direct_unit(
    chaser: str,
    runner: str,
    seed: int | tuple[int, int],
    options: dict[str, Any],
    chaser_opts: dict[str, Any],
    runner_opts: dict[str, Any],
    env_kwargs: dict[str, Any],
) -> dict[str, Any]:
    """One real env episode (``seed``: see :func:`pursuit_env.evaluation.run_episode`)."""
    res = _play(chaser, runner, seed, options, chaser_opts, runner_opts, env_kwargs)
    return {
        "detected": res.detected,
        "detection_step": res.detection_step,
        "runtime_s": res.runtime_s,
    }


# -- the run -----------------------------------------------------------------------------------
def restart_draw(city_name: str, seed: int, restart: int) -> dict[str, str]:
    """Starts and goal of a general-protocol restart (paired across scenarios)."""
    from pursuit_env import load_city

    names = list(load_city(city_name).landmark_names)
    rng = np.random.default_rng(unit_seed(seed, "starts", restart))
    c, r, g = rng.choice(len(names), size=3, replace=False)
    return {"chaser_start": names[c], "runner_start": names[r], "runner_goal": names[g]}


RUN_KEYS_FREE = ("workers", "backend", "out", "restarts")  # may change when resuming a run

CONFIG_KEYS = (
    "out",
    "chasers",
    "runners",
    "protocol",
    "restarts",
    "K",
    "L",
    "T",
    "runner_candidates",
    "gaze",
    "runner_path_seeds",
    "fov",
    "city",
    "seed",
    "workers",
    "backend",
    "direct",
    "path_bank",
    "rrt_backend",
    "alpha",
    "M",
    "inner_M",
    "model_view_range",
    "model_fov",
    "robust_actions",
)
"""The keys of a run's ``config.json`` and of its summary's ``args``, in their order: the
config's own fields and its planner options, flat (the format of every results folder)."""

ROW_OPTIONS = (
    "K", "L", "T", "M", "inner_M", "alpha", "rrt_backend", "model_view_range", "model_fov",
    "robust_actions",
)  # fmt: skip
"""The run's options that every episode row repeats, in the rows' order; the keys of
:data:`ADDED_KEY_DEFAULTS` only when not at their default (as in ``config.json``)."""

GAZE_RULES = ("belief", "mean", "oracle")
"""The tournament's gaze rules: the acting chaser looks where its belief has the most mass in
sight (``belief``) or along the weighted-mean direction of its belief (``mean``), or the env
gives it the ground-truth gaze at the runner (``oracle``, the original code's)."""

ADDED_KEY_DEFAULTS = {
    "model_view_range": 0.4,
    "model_fov": DEFAULT_FOV_DEG,
    "robust_actions": False,
}
"""Config keys added since the first runs, with the value older runs used: a run's
``config.json`` and rows hold them only when they differ from it, so the folders of runs at the
defaults keep one format, and older runs resume."""


@dataclass(frozen=True)
class TournamentConfig:
    """Arguments of a tournament (the options of ``scripts/tournament.py``).

    ``planner`` holds the planners' options (:class:`~planners.experiments.options.
    PlannerOptions`: ``K``, ``L``, ``runner_candidates``, ``M``, ``inner_M``, ``alpha``,
    ``rrt_backend``).  ``T``, ``fov`` and ``gaze`` left unset (or None) default by protocol
    (general: 28, 45, belief; paper: 15, 40, both rules).  Invalid values raise
    :class:`~planners.errors.ExperimentConfigError` (a ``ValueError``) naming the field; an
    unknown agent spec :class:`~planners.errors.AgentConfigError`.
    """

    out: Path
    chasers: tuple[str, ...] = ("smart", "smartest")
    runners: tuple[str, ...] = ("naive", "smarter")
    protocol: str = "general"
    restarts: int = 50
    T: int = 0  # 0 or None: by protocol
    gaze: tuple[str, ...] = ()  # empty or None: by protocol
    runner_path_seeds: int = 20
    fov: float = 0.0  # 0 or None: by protocol
    city: str = "bremen"
    seed: int = 0
    workers: int = 1
    backend: str = "local"
    direct: bool = False
    path_bank: int | None = None
    planner: PlannerOptions = field(default_factory=PlannerOptions)
    model_view_range: float = 0.4  # the planners' models: view range (inf: unlimited)
    model_fov: float = 0.0  # the planners' models: cone in degrees (0 or None: 45)
    robust_actions: bool = False  # the planners' float32 actions: carried out as planned

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "out", Path(self.out))
        check_one_of("protocol", self.protocol, ("general", "paper"))
        paper = self.protocol == "paper"
        if not self.T:
            set_(self, "T", PAPER["T"] if paper else DEFAULT_MAX_CYCLES)
        if not self.fov:
            set_(self, "fov", PAPER["fov_deg"] if paper else DEFAULT_FOV_DEG)
        if not self.gaze:
            set_(self, "gaze", ("oracle", "belief") if paper else ("belief",))
        if not self.model_fov:
            set_(self, "model_fov", ADDED_KEY_DEFAULTS["model_fov"])
        for name in ("chasers", "runners", "gaze"):
            set_(self, name, tuple(getattr(self, name)))
        if not self.chasers or not self.runners:
            raise ExperimentConfigError("give at least one chaser and one runner")
        bad_gaze = sorted(set(self.gaze) - set(GAZE_RULES))
        if bad_gaze:
            raise ExperimentConfigError(
                f"gaze must be among {', '.join(GAZE_RULES)}, got {list(self.gaze)}"
            )
        if "mean" in self.gaze and not self.direct:
            raise ExperimentConfigError(
                "gaze 'mean' changes how the chaser acts: it needs direct episodes (--direct)"
            )
        if not isinstance(self.planner, PlannerOptions):
            raise ExperimentConfigError(
                f"planner must be a PlannerOptions, got {type(self.planner).__name__}"
            )
        for name in ("restarts", "T", "runner_path_seeds", "workers"):
            check_count(name, getattr(self, name))
        check_one_of("backend", self.backend, ("local", "ray"))
        if self.path_bank is not None:
            check_count("path_bank", self.path_bank)
        for name in ("fov", "model_fov"):
            check_number(name, getattr(self, name))
            if not 0.0 < getattr(self, name) <= 360.0:
                raise OptionError(name, "in (0, 360] degrees", getattr(self, name))
        if not isinstance(self.robust_actions, bool):
            raise ExperimentConfigError(
                f"robust_actions must be a bool, got {self.robust_actions!r}"
            )
        vr = self.model_view_range
        if isinstance(vr, bool) or not isinstance(vr, (int, float)) or not vr > 0.0:
            raise OptionError("model_view_range", "a number > 0 (inf: unlimited)", vr)
        self.agents()  # every spec parses

    def agents(self) -> tuple[list[AgentSpec], list[AgentSpec]]:
        """The chasers' and the runners' parsed specs."""
        return (
            [AgentSpec.parse("chaser", s, TOURNAMENT_KINDS) for s in self.chasers],
            [AgentSpec.parse("runner", s, TOURNAMENT_KINDS) for s in self.runners],
        )

    def as_dict(self) -> dict[str, Any]:
        """The arguments with their types (the run's ``config.json`` and summary ``args``):
        :data:`CONFIG_KEYS`, the planner options flat among the config's own fields."""
        options = self.planner.as_dict()
        d = {k: options[k] if k in options else getattr(self, k) for k in CONFIG_KEYS}
        d["out"] = str(self.out)
        for k, default in ADDED_KEY_DEFAULTS.items():
            if d[k] == default:
                del d[k]
        return d


def validate(args: TournamentConfig) -> None:
    """Check what would otherwise fail inside the first unit: the city, the agent specs and
    options, the paper protocol's landmarks (raises before anything is written)."""
    from pursuit_env import load_city

    city = load_city(args.city)
    if args.protocol == "paper":
        missing = [
            PAPER[k]
            for k in ("chaser_start", "runner_start", "runner_goal")
            if PAPER[k] not in city.landmark_names
        ]
        if missing:
            raise ExperimentConfigError(
                f"the paper protocol needs landmarks {sorted(set(missing))} that city "
                f"{city.name!r} lacks (it has {', '.join(city.landmark_names)})"
            )
    base = _base_opts(args)
    for spec in (s for group in args.agents() for s in group):
        if spec.path is not None:
            path = Path(spec.path)
            if not path.exists() and not path.with_suffix(".zip").exists():
                raise FileNotFoundError(
                    f"no SB3 model at {str(path)!r} ({spec.role} {spec.spec!r})"
                )
            continue
        if not spec.plans:
            continue
        opts = (
            _chaser_opts(args, base, spec)
            if spec.role == "chaser"
            else _runner_opts(args, base, spec)
        )
        opts.pop("runner_path_bank", None)  # the bank file is built once the run starts
        build_policy(spec, city, opts, args.T).close()


def _episode_key(r: dict[str, Any]) -> tuple[Any, ...]:
    return (r["scenario"], r["restart"], r.get("runner_path"), r["gaze"])


def write_summary(args: TournamentConfig, log: JsonlLog) -> dict[str, Any]:
    """Write ``summary.json`` and ``summary.md`` from the rows of ``log``."""
    summary = summarize(log.rows, args)
    atomic_write_json(args.out / "summary.json", summary)
    atomic_write_text(args.out / "summary.md", summary_markdown(summary))
    return summary


def run_tournament(args: TournamentConfig, summary_only: bool = False) -> dict[str, Any]:
    """Run (or resume) the tournament in ``args.out``; returns the summary.

    Nothing is written before the arguments, the city and the agents check out, and an old
    ``config.json`` locks the folder only once a unit of its run finished.
    """
    out = args.out
    log_file = out / "episodes.jsonl"
    project_commit()  # the commit at the start of the run is the one every row records
    if summary_only:
        if not log_file.exists():
            raise FileNotFoundError(f"no episodes to summarise in {out}")
        return write_summary(args, JsonlLog(log_file, key=_episode_key))
    validate(args)
    config = args.as_dict()
    started = log_file.exists() and log_file.stat().st_size > 0
    started = started or any((out / "rollouts").glob("*.npz"))
    check_run_config(
        out, config, ignore=RUN_KEYS_FREE, started=started, defaults=ADDED_KEY_DEFAULTS
    )
    (out / "rollouts").mkdir(parents=True, exist_ok=True)
    write_run_config(out, config)
    chasers, runners = args.agents()
    env_kwargs = {"city": args.city, "max_cycles": args.T, "fov_deg": args.fov}
    base_opts = _base_opts(args)
    log = JsonlLog(log_file, key=_episode_key)
    if args.path_bank is not None:
        from planners.agents import ensure_path_bank_file

        ensure_path_bank_file(
            args.out / f"path_bank_M{args.path_bank}_T{args.T}.npz",
            args.city,
            args.T,
            args.path_bank,
            args.seed,
            backend=args.planner.rrt_backend,  # type: ignore[arg-type]
        )
    if args.direct or any(r.reacts for r in runners):
        run_direct(args, chasers, runners, env_kwargs, base_opts, log)
    else:
        run_scored(args, chasers, runners, env_kwargs, base_opts, log)
    return write_summary(args, log)


def _base_opts(args: TournamentConfig) -> dict[str, Any]:
    """Planner options shared by both roles."""
    return {
        "max_cycles": args.T,
        "view_range": args.model_view_range,
        "fov_deg": args.model_fov,
        "robust_actions": args.robust_actions,
    }


def _chaser_opts(args: TournamentConfig, base: dict[str, Any], spec: AgentSpec) -> dict[str, Any]:
    if not spec.plans:
        return {}
    opts = dict(base, **args.planner.chaser_kwargs())
    if args.path_bank is not None:
        opts["runner_path_bank"] = str(args.out / f"path_bank_M{args.path_bank}_T{args.T}.npz")
    if args.protocol == "paper":
        opts["runner_start"] = PAPER["runner_start"]
    return opts


def _runner_opts(args: TournamentConfig, base: dict[str, Any], spec: AgentSpec) -> dict[str, Any]:
    if not spec.plans:
        return {}
    return dict(base, **args.planner.runner_kwargs())


def _episode_list(
    args: TournamentConfig,
) -> list[tuple[int, int | None, dict[str, str], int, int]]:
    """(restart, runner_path, options, chaser seed, runner seed) of every episode."""
    if args.protocol == "paper":
        opts = {k: PAPER[k] for k in ("chaser_start", "runner_start", "runner_goal")}
        return [
            (i, j, opts, unit_seed(args.seed, "chaser", i), unit_seed(args.seed, "runner-path", j))
            for j in range(args.runner_path_seeds)
            for i in range(args.restarts)
        ]
    return [
        (
            i,
            None,
            restart_draw(args.city, args.seed, i),
            unit_seed(args.seed, "chaser", i),
            unit_seed(args.seed, "runner", i),
        )
        for i in range(args.restarts)
    ]


def scenario_name(chaser: AgentSpec, runner: AgentSpec) -> str:
    """A pairing's name in the rows and reports, e.g. ``"smart chaser vs naive runner"``."""
    return f"{chaser.name} chaser vs {runner.name} runner"


def episode_row(
    args: TournamentConfig,
    scenario: str,
    chaser: AgentSpec,
    runner: AgentSpec,
    restart: int,
    path: int | None,
    gaze: str,
    seed: int,
    options: dict[str, str],
    step: int | None,
    runtime_s: float,
    mode: str,
) -> dict[str, Any]:
    """One row of ``episodes.jsonl`` (its run options: :data:`ROW_OPTIONS` of the config)."""
    config = args.as_dict()
    return {
        "protocol": args.protocol,
        "scenario": scenario,
        "chaser": chaser.spec,
        "runner": runner.spec,
        "restart": restart,
        "runner_path": path,
        "gaze": gaze,
        "seed": seed,
        **options,
        "detected": step is not None,
        "detection_step": step,
        **{k: config[k] for k in ROW_OPTIONS if k in config},
        "runtime_s": runtime_s,
        "mode": mode,
        "commit": project_commit(),
    }


def run_scored(
    args: TournamentConfig,
    chasers: list[AgentSpec],
    runners: list[AgentSpec],
    env_kwargs: dict[str, Any],
    base: dict[str, Any],
    log: JsonlLog,
) -> None:
    from pursuit_env import load_city
    from pursuit_env.evaluation import Trajectory, first_detection

    episodes = _episode_list(args)
    roll = args.out / "rollouts"
    units: list[tuple[Any, ...]] = []
    chaser_files: dict[tuple[str, int], Path] = {}
    runner_files: dict[tuple[str, int], Path] = {}

    def want(
        files: dict[tuple[str, int], Path], who: AgentSpec, key: int, f: Path, *unit: Any
    ) -> None:
        """Name the rollout file of ``who`` at ``key`` and queue its unit if it is missing."""
        if (who.name, key) not in files:
            files[(who.name, key)] = f
            if not npz_complete(f):
                units.append((who.role, who.spec, str(key), *unit, env_kwargs, str(f)))

    for restart, path, opts, c_seed, r_seed in episodes:
        for c in chasers:
            f = roll / f"chaser-{c.name}-restart{restart:04d}.npz"
            want(chaser_files, c, restart, f, c_seed, opts, _chaser_opts(args, base, c))
        rkey = path if path is not None else restart
        for r in runners:
            f = roll / f"runner-{r.name}-{'path' if path is not None else 'restart'}{rkey:04d}.npz"
            want(runner_files, r, rkey, f, r_seed, opts, _runner_opts(args, base, r))
    # runners first (cheap), then chasers; rows are scored as soon as both sides exist
    units.sort(key=lambda u: u[0] != "runner")
    city = load_city(args.city)

    trajectories: dict[Path, Trajectory] = {}  # the saved rollouts, each read once

    def load(f: Path) -> Trajectory:
        if f not in trajectories:
            z = np.load(f)
            trajectories[f] = Trajectory(
                z["positions"], z["gazes"], runtime_s=float(z["runtime_s"])
            )
        return trajectories[f]

    def detection(chaser: Trajectory, runner_positions: np.ndarray, gaze: str) -> int | None:
        """The env's first detection step of the two trajectories under ``gaze``'s rule."""
        rule = "oracle" if gaze == "oracle" else "action"
        return first_detection(city, chaser, runner_positions, args.fov, math.inf, rule)

    def add_row(
        pair: tuple[int, int | None, str, str],
        gaze: str,
        c_seed: int,
        opts: dict[str, str],
        step: int | None,
        runtime_s: float,
        mode: str,
    ) -> None:
        restart, path, c_name, r_name = pair
        c, r = specs[c_name], specs[r_name]
        scen = scenario_name(c, r)
        log.append(
            episode_row(args, scen, c, r, restart, path, gaze, c_seed, opts, step, runtime_s, mode)
        )

    specs = {s.name: s for s in (*chasers, *runners)}
    replans: dict[Path, int | None] = {}
    # pairings to play: (restart, path, chaser, runner) -> (unit, the gaze rules it scores)
    redo: dict[tuple[int, int | None, str, str], tuple[tuple[Any, ...], list[str]]] = {}

    def score_ready() -> None:
        for restart, path, opts, c_seed, r_seed in episodes:
            rkey = path if path is not None else restart
            for c in chasers:
                cf = chaser_files[(c.name, restart)]
                if not cf.exists():
                    continue
                for r in runners:
                    rf = runner_files[(r.name, rkey)]
                    if not rf.exists():
                        continue
                    if rf not in replans:
                        replans[rf] = runner_replan_step(rf)
                    pair = (restart, path, c.name, r.name)
                    if pair in redo:
                        continue
                    for gaze in args.gaze:
                        if (scenario_name(c, r), restart, path, gaze) in log:
                            continue
                        ct, rt = load(cf), load(rf)
                        step = detection(ct, rt.positions, gaze)
                        t_r = replans[rf]
                        if t_r is not None and (step is None or step > t_r):
                            # the runner left its plan at t_r and re-planned from what it had
                            # seen of a chaser that stood still: play the pairing for real
                            if pair not in redo:
                                unit = (
                                    c.spec, r.spec, (c_seed, r_seed), opts,
                                    _chaser_opts(args, base, c), _runner_opts(args, base, r),
                                    env_kwargs,
                                )  # fmt: skip
                                redo[pair] = (unit, [])
                            redo[pair][1].append(gaze)
                            continue
                        runtime = ct.runtime_s + rt.runtime_s
                        add_row(pair, gaze, c_seed, opts, step, runtime, "scored-rollouts")

    score_ready()
    for _ in run_units(rollout_unit, units, args.workers, args.backend, desc="rollouts"):
        score_ready()  # each rollout saved its trajectory file; score what is now complete
    keys = {id(unit): pair for pair, (unit, _) in redo.items()}
    plays = [unit for unit, _ in redo.values()]
    for u, res in run_units(pairing_unit, plays, args.workers, args.backend, desc="replanned"):
        pair = keys[id(u)]
        ct = Trajectory(res["chaser_positions"], res["chaser_gazes"])
        opts, c_seed = u[3], u[2][0]
        for gaze in redo[pair][1]:
            step = detection(ct, res["runner_positions"], gaze)
            add_row(pair, gaze, c_seed, opts, step, res["runtime_s"], "played-pairing")


def pairing_unit(
    chaser: str,
    runner: str,
    seeds: tuple[int, int],
    options: dict[str, Any],
    chaser_opts: dict[str, Any],
    runner_opts: dict[str, Any],
    env_kwargs: dict[str, Any],
) -> dict[str, Any]:
    """The agents of a chaser rollout and a runner rollout (``seeds``: their rollout seeds)
    played together, detection off, as the rollouts are: both trajectories, to be scored with
    the env's detection rule like a pair of rollouts (``runtime_s``: the episode's)."""
    ek = dict(env_kwargs, chaser_gaze="action", detection=False)
    res = _play(chaser, runner, seeds, options, chaser_opts, runner_opts, ek)
    return {
        "chaser_positions": res.chaser.positions,
        "chaser_gazes": res.chaser.gazes,
        "runner_positions": res.runner.positions,
        "runtime_s": res.runtime_s,
    }


def runner_replan_step(rollout_file: Path) -> int | None:
    """The first step ``t >= 1`` at which the runner of a saved rollout decided again (it left
    its plan, or re-plans on a schedule), or ``None``.  Up to that step its trajectory is the
    one of any direct episode with the same seed; after it, the runner's decision used what it
    had seen of the chaser, which stood still in the rollout.  ``None`` also for rollouts saved
    before the decision steps were recorded."""
    z = np.load(rollout_file)
    if "decision_t" not in z:
        return None
    dt = z["decision_t"]
    later = [t for t in range(1, len(dt)) if dt[t] == t]
    return later[0] if later else None


def run_direct(
    args: TournamentConfig,
    chasers: list[AgentSpec],
    runners: list[AgentSpec],
    env_kwargs: dict[str, Any],
    base: dict[str, Any],
    log: JsonlLog,
) -> None:
    units = []
    meta = {}
    for gaze in args.gaze:
        ek = dict(env_kwargs, chaser_gaze="oracle" if gaze == "oracle" else "action")
        for restart, path, opts, c_seed, _ in _episode_list(args):
            for c in chasers:
                c_opts = _chaser_opts(args, base, c)
                if gaze == "mean" and c.plans:
                    c_opts["gaze"] = "mean"
                for r in runners:
                    scen = scenario_name(c, r)
                    if (scen, restart, path, gaze) in log:
                        continue
                    u = (
                        c.spec,
                        r.spec,
                        c_seed,
                        opts,
                        c_opts,
                        _runner_opts(args, base, r),
                        ek,
                    )
                    units.append(u)
                    meta[id(u)] = (scen, restart, path, gaze, c, r, opts, c_seed)
    for u, res in run_units(direct_unit, units, args.workers, args.backend, desc="episodes"):
        scen, restart, path, gaze, c, r, opts, c_seed = meta[id(u)]
        log.append(
            episode_row(
                args,
                scen,
                c,
                r,
                restart,
                path,
                gaze,
                c_seed,
                opts,
                res["detection_step"],
                res["runtime_s"],
                "direct",
            )
        )


# -- summary -----------------------------------------------------------------------------------
def summarize(rows: list[dict[str, Any]], args: TournamentConfig) -> dict[str, Any]:
    groups: dict[tuple[str, str], dict[str, list[dict[str, Any]]]] = {}
    for r in rows:
        groups.setdefault((r["protocol"], r["gaze"]), {}).setdefault(r["scenario"], []).append(r)
    out: dict[str, Any] = {"args": args.as_dict(), "tables": []}
    for (protocol, gaze), scen in sorted(groups.items()):
        views: list[tuple[str, int | None]] = [("all paths", None)]
        if protocol == "paper":
            views = [("first path", 0), ("all paths", None)]
        for view, only_path in views:
            table: dict[str, Any] = {
                "protocol": protocol,
                "gaze": gaze,
                "view": view,
                "rates": [],
                "mcnemar": [],
            }
            outcome: dict[str, dict[tuple[int, Any], bool]] = {}
            for name, rs in sorted(scen.items()):
                sel = [r for r in rs if only_path is None or r["runner_path"] == only_path]
                x, n = sum(r["detected"] for r in sel), len(sel)
                lo, hi = wilson_interval(x, n)
                table["rates"].append(
                    {
                        "scenario": name,
                        "detected": x,
                        "n": n,
                        "rate": x / n if n else math.nan,
                        "wilson95": [lo, hi],
                    }
                )
                outcome[name] = {(r["restart"], r["runner_path"]): bool(r["detected"]) for r in sel}
            for a, b in combinations(sorted(outcome), 2):
                keys = sorted(set(outcome[a]) & set(outcome[b]), key=str)
                if keys:
                    t = mcnemar_exact([outcome[a][k] for k in keys], [outcome[b][k] for k in keys])
                    table["mcnemar"].append({"a": a, "b": b, "pairs": len(keys), **t})
            out["tables"].append(table)
        if protocol == "paper":
            per_path: dict[str, dict[int, list[bool]]] = {}
            for name, rs in scen.items():
                for r in rs:
                    per_path.setdefault(name, {}).setdefault(r["runner_path"], []).append(
                        bool(r["detected"])
                    )
            out.setdefault("per_path", []).append(
                {
                    "gaze": gaze,
                    "rates": {
                        name: {str(j): (sum(v), len(v)) for j, v in sorted(d.items())}
                        for name, d in sorted(per_path.items())
                    },
                }
            )
    return out


def summary_markdown(summary: dict[str, Any]) -> str:
    lines = []
    for t in summary["tables"]:
        lines.append(f"### {t['protocol']} protocol, {t['gaze']} gaze, {t['view']}\n")
        lines.append("| scenario | detected | rate | 95% Wilson |")
        lines.append("|---|---|---|---|")
        for r in t["rates"]:
            lo, hi = r["wilson95"]
            lines.append(
                f"| {r['scenario']} | {r['detected']}/{r['n']} | {r['rate']:.2f} | [{lo:.2f}, {hi:.2f}] |"
            )
        if t["mcnemar"]:
            lines.append("\n| McNemar: A | B | pairs | only A | only B | p |")
            lines.append("|---|---|---|---|---|---|")
            for m in t["mcnemar"]:
                lines.append(
                    f"| {m['a']} | {m['b']} | {m['pairs']} | {m['a_only']} | {m['b_only']} | {m['p_value']:.3g} |"
                )
        lines.append("")
    for pp in summary.get("per_path", []):
        names = sorted(pp["rates"])
        paths = sorted({j for n in names for j in pp["rates"][n]}, key=int)
        lines.append(
            f"### paper protocol, {pp['gaze']} gaze: detection rate per fixed runner path\n"
        )
        lines.append("| path | " + " | ".join(names) + " |")
        lines.append("|---|" + "---|" * len(names))
        for j in paths:
            cells = []
            for n in names:
                x, m = pp["rates"][n].get(j, (0, 0))
                cells.append(f"{x}/{m}" if m else "")
            lines.append(f"| {j} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
