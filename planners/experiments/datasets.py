"""Planner episodes as Minari datasets (offline RL / imitation data), recorded through the Gym ids.

The recorded agent plays one role through that role's Gym id,
``gymnasium.make("pursuit_env/Chaser-v0", opponent=..., opponent_options=...)`` (or
``Runner-v0``), and gets exactly the observation and info the env returns; what is stored is
exactly what the env gave and took: observations ``(T+1, 14)`` float32 (the reset's and every
step's), actions ``(T, 3)`` float32 (as passed to ``step``), rewards, terminations and
truncations ``(T,)``, and the infos ``(T+1, ...)`` (``position``, ``gaze``, ``step``,
``detected``, ``observed_other``, ``goal_index``, ``at_goal``).

Seeds.  Episode ``i`` resets the env with ``seed = unit_seed(run seed, "episode", i)`` and the
recorded agent with ``agent_seed = unit_seed(run seed, "agent", i)``; the opponent is seeded by
the env from its reset seed (:class:`~pursuit_env.wrappers.SingleAgentEnv`).  So replaying the
stored actions in ``dataset.recover_environment()`` reset with the episode's ``seed`` gives the
same observations, rewards and terminations bit for bit; both seeds are in the episode's Minari
metadata.  The keys do not name the policy: two runs with the same seed (a smart and a random
chaser, say) play the same starts, goals and opponents (paired).

Runs are resumable and parallel like the tournament: every episode is a unit of
:func:`~planners.experiments.parallel.run_units`, saved atomically as ``OUT/episodes/
episode-NNNNN.npz`` when it ends; a re-run with the same arguments skips finished episodes
(``episodes`` and ``workers`` may change).  At the end the Minari dataset is built from all
finished episodes into ``OUT/datasets`` (a local Minari root, rebuilt whole on every run: no
hub, no network)::

    from planners.experiments.datasets import DatasetConfig, record_dataset, load_dataset
    record_dataset(DatasetConfig(out="out/ds", role="chaser", level="smart", episodes=100))
    ds = load_dataset("out/ds", "pursuit/smart-chaser-v0")   # MINARI_DATASETS_PATH=out/ds/datasets

The dataset needs the optional extra ``data`` (``pip install 'pursuit[data]'``: Minari with
its HDF5 storage).  ``scripts/record_dataset.py`` is the command line.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import ExperimentConfigError, MissingExtraError
from planners.experiments.options import (
    PlannerOptions,
    check_count,
    check_one_of,
    is_planner_level,
)
from planners.experiments.parallel import run_units, unit_seed
from planners.experiments.stats import wilson_interval
from planners.experiments.storage import (
    atomic_write_json,
    check_run_config,
    npz_complete,
    project_commit,
    save_npz_atomic,
    write_run_config,
)
from pursuit_env.config import DEFAULT_MAX_CYCLES

__all__ = [
    "DatasetConfig",
    "DatasetConfigError",
    "MissingDataExtraError",
    "INFO_KEYS",
    "MINARI_EXTRA",
    "build_policy",
    "default_dataset_id",
    "episode_seeds",
    "episode_unit",
    "load_dataset",
    "load_episode",
    "minari_root",
    "play_episode",
    "record_dataset",
    "record_episodes",
    "summarize_episodes",
]

MINARI_EXTRA = "pip install 'pursuit[data]'"
INFO_KEYS = ("position", "gaze", "step", "detected", "observed_other", "goal_index", "at_goal")
"""The keys of the env's infos, stored per step (``info_<key>`` in the episode files)."""

RUN_KEYS_FREE = ("out", "workers", "episodes", "dataset_id")  # may change when resuming
CONFIG_KEYS = (
    "out",
    "role",
    "level",
    "opponent",
    "K",
    "L",
    "runner_candidates",
    "episodes",
    "seed",
    "workers",
    "T",
    "city",
    "dataset_id",
    "dataset",
    "M",
    "inner_M",
    "alpha",
    "rrt_backend",
)
"""The keys of a run's ``config.json`` in their order (the planner options flat among the
config's fields; a folder made before ``M``, ``inner_M``, ``alpha`` and ``rrt_backend`` were
recorded resumes at their defaults)."""


class DatasetConfigError(ExperimentConfigError):
    """A recording run's argument that cannot run (a field out of range, an unknown level, a
    malformed dataset id); the scripts print it as one line."""


class MissingDataExtraError(MissingExtraError):
    """Minari (the optional extra ``data``) is not installed."""


def _planner_names() -> dict[str, dict[str, int]]:
    from planners.agents import LEVEL_NAMES

    return LEVEL_NAMES


def _is_planner_level(role: str, spec: str) -> bool:
    return is_planner_level(role, spec)


def default_dataset_id(role: str, level: str) -> str:
    """``pursuit/<level>-<role>-v0``: e.g. ``pursuit/smart-chaser-v0``."""
    name = level.split(":", 1)[0] if ":" in level else level
    return f"pursuit/{name}-{role}-v0"


@dataclass(frozen=True)
class DatasetConfig:
    """Arguments of a recording run (the options of ``scripts/record_dataset.py``).

    ``level`` is the recorded agent: a planner level of ``role`` (an int or a name: chaser
    naive/smart/smartest, runner naive/smarter/smartest), a named non-planner opponent of the
    env (``random``, ``scripted``) as a baseline, or ``bc:PATH`` (a behaviour-cloned policy
    file of :mod:`planners.experiments.bc`).  ``opponent`` is the other role, a registered
    opponent name (default ``naive``).  ``planner`` holds the planner options of every planner
    in the run, the recorded agent's and a planner opponent's
    (:class:`~planners.experiments.options.PlannerOptions`).  ``dataset=False`` records the
    episode files and the summary only (evaluation runs).  Invalid values raise
    :class:`DatasetConfigError` naming the field (an
    :class:`~planners.experiments.options.OptionError` for a bad number).
    """

    out: Path
    role: str = "chaser"
    level: str = "smart"
    opponent: str = "naive"
    episodes: int = 100
    seed: int = 0
    workers: int = 1
    T: int = DEFAULT_MAX_CYCLES
    city: str = "bremen"
    dataset_id: str | None = None
    dataset: bool = True
    planner: PlannerOptions = field(default_factory=PlannerOptions)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "out", Path(self.out))
        check_one_of("role", self.role, ("chaser", "runner"))
        set_(self, "level", str(self.level))
        set_(self, "opponent", str(self.opponent))
        if not isinstance(self.planner, PlannerOptions):
            raise DatasetConfigError(f"planner must be a PlannerOptions, got {self.planner!r}")
        for name in ("episodes", "T", "workers"):
            check_count(name, getattr(self, name))
        check_count("seed", self.seed, low=0)
        if self.dataset_id is None:
            set_(self, "dataset_id", default_dataset_id(self.role, self.level))

    @property
    def other_role(self) -> str:
        return "runner" if self.role == "chaser" else "chaser"

    @property
    def env_id(self) -> str:
        from pursuit_env.wrappers import ENV_IDS

        return ENV_IDS[self.role]

    def planner_options(self) -> dict[str, Any]:
        """The options of every planner in the run (the recorded agent and a planner
        opponent): keyword options of :func:`planners.make_agent`."""
        return self.planner.agent_kwargs()

    def env_kwargs(self) -> dict[str, Any]:
        """The keywords of ``gymnasium.make(env_id, **kwargs)`` (all JSON: the dataset's env
        spec can rebuild the env)."""
        kw: dict[str, Any] = {"opponent": self.opponent, "max_cycles": self.T, "city": self.city}
        if _is_planner_level(self.other_role, self.opponent):
            kw["opponent_options"] = self.planner_options()
        return kw

    def as_dict(self) -> dict[str, Any]:
        """The arguments (the run's ``config.json``): the config's fields with the planner
        options flat (:data:`CONFIG_KEYS`)."""
        options = self.planner.as_dict()
        d = {k: options[k] if k in options else getattr(self, k) for k in CONFIG_KEYS}
        d["out"] = str(self.out)
        return d


def episode_seeds(seed: int, index: int) -> tuple[int, int]:
    """(env reset seed, recorded agent's seed) of episode ``index`` of a run seeded ``seed``."""
    return unit_seed(seed, "episode", index), unit_seed(seed, "agent", index)


# -- the recorded agent ----------------------------------------------------------------------------
def _ensure_planner_opponents() -> None:
    """The planner opponents come from the installed project's entry point; a checkout run
    through PYTHONPATH against an older install lacks it (spawned workers included)."""
    from pursuit_env import opponents

    if "naive" not in opponents.available_opponents():
        from planners.opponents import register

        register(opponents.REGISTRY)


def build_policy(role: str, spec: str, env: Any, options: dict[str, Any]) -> Any:
    """The recorded agent of ``spec`` for the Gym env ``env`` (see :class:`DatasetConfig`):
    a planner built for the env's game (``make_agent(..., env=<its EnvConfig>, **options)``),
    a named opponent of the env, or ``bc:PATH``."""
    cfg = env.unwrapped.parallel_env.config
    if spec.startswith("bc:"):
        from planners.experiments.bc_policy import BCPolicy

        return BCPolicy.load(spec.split(":", 1)[1])
    if _is_planner_level(role, spec):
        from planners import make_agent

        return make_agent(role, spec, env=cfg, **options)  # type: ignore[arg-type]
    from pursuit_env.opponents import make_opponent

    _ensure_planner_opponents()
    return make_opponent(
        spec, role, city=cfg.resolved_city, speed=cfg.speed, max_cycles=cfg.max_cycles
    )


def play_episode(env: Any, policy: Any, seed: int, policy_seed: int) -> dict[str, np.ndarray]:
    """One episode of ``policy`` in the Gym env ``env``: ``env.reset(seed=seed)``,
    ``policy.reset(policy_seed)``, then ``policy.act(obs, info)`` on exactly what the env
    returned until it terminates or truncates.  Returns the episode's arrays (the layout of the
    episode files: ``observations``, ``actions``, ``rewards``, ``terminations``,
    ``truncations``, ``info_<key>``, ``seed``, ``agent_seed``, ``runtime_s``)."""
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed)
    policy.reset(policy_seed)
    observations, infos = [np.array(obs, copy=True)], [info]
    actions, rewards, terms, truncs = [], [], [], []
    while True:
        action = np.array(policy.act(obs, info), copy=True)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        observations.append(np.array(obs, copy=True))
        rewards.append(reward)
        terms.append(terminated)
        truncs.append(truncated)
        infos.append(info)
        if terminated or truncated:
            break
    out: dict[str, np.ndarray] = {
        "observations": np.stack(observations),
        "actions": np.stack(actions),
        "rewards": np.asarray(rewards, dtype=np.float64),
        "terminations": np.asarray(terms, dtype=np.bool_),
        "truncations": np.asarray(truncs, dtype=np.bool_),
    }
    for k in INFO_KEYS:
        out[f"info_{k}"] = np.asarray([i[k] for i in infos])
    out["seed"] = np.int64(seed)
    out["agent_seed"] = np.int64(policy_seed)
    out["runtime_s"] = np.float64(time.perf_counter() - t0)
    return out


def episode_unit(
    env_id: str,
    env_kwargs: dict[str, Any],
    role: str,
    spec: str,
    options: dict[str, Any],
    index: int,
    seed: int,
    agent_seed: int,
    out_file: str,
) -> dict[str, Any]:
    """One recorded episode (a unit of work, top level: picklable): play it, save its arrays
    to ``out_file`` atomically, return its summary."""
    import gymnasium as gym

    import pursuit_env  # noqa: F401  (registers the Gym ids in a fresh worker)

    _ensure_planner_opponents()
    env = gym.make(env_id, **env_kwargs)
    policy = build_policy(role, spec, env, options)
    try:
        arrays = play_episode(env, policy, seed, agent_seed)
    finally:
        if hasattr(policy, "close"):
            policy.close()
        env.close()
    arrays["index"] = np.int64(index)
    save_npz_atomic(out_file, **arrays)  # complete or absent
    return {
        "index": index,
        "steps": int(len(arrays["rewards"])),
        "terminated": bool(arrays["terminations"][-1]),
        "runtime_s": float(arrays["runtime_s"]),
    }


def load_episode(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """The arrays of one episode file."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# -- Minari ---------------------------------------------------------------------------------------
def _require_minari() -> Any:
    try:
        import minari
    except ImportError as exc:
        raise MissingDataExtraError(
            f"Minari datasets need the optional extra 'data': {MINARI_EXTRA} ({exc})"
        ) from exc
    return minari


def minari_root(out: str | os.PathLike[str]) -> Path:
    """The local Minari root of a run folder (``OUT/datasets``)."""
    return Path(out) / "datasets"


@contextlib.contextmanager
def _datasets_path(root: Path) -> Iterator[None]:
    """``MINARI_DATASETS_PATH=root`` for the duration (Minari reads it on every call)."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def load_dataset(out: str | os.PathLike[str], dataset_id: str) -> Any:
    """``minari.load_dataset(dataset_id)`` from the run folder ``out`` (local; never
    downloads)."""
    minari = _require_minari()
    with _datasets_path(minari_root(out)):
        return minari.load_dataset(dataset_id, download=False)


def _check_dataset_id(dataset_id: str) -> None:
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except ValueError as exc:  # "Malformed dataset ID ..."
        raise DatasetConfigError(str(exc)) from None


def build_minari_dataset(
    args: DatasetConfig, episodes: list[dict[str, np.ndarray]], env: Any
) -> Path:
    """Write the Minari dataset of ``episodes`` (in index order) into ``OUT/datasets``,
    replacing what was there: built in a scratch root, then swapped in."""
    minari = _require_minari()
    from minari.data_collector import EpisodeBuffer

    assert args.dataset_id is not None
    buffers = [
        EpisodeBuffer(
            id=i,
            seed=int(ep["seed"]),
            observations=ep["observations"],
            actions=ep["actions"],
            rewards=ep["rewards"],
            terminations=ep["terminations"],
            truncations=ep["truncations"],
            infos={k: ep[f"info_{k}"] for k in INFO_KEYS},
        )
        for i, ep in enumerate(episodes)
    ]
    root = minari_root(args.out)
    scratch = args.out / ".datasets-build"
    shutil.rmtree(scratch, ignore_errors=True)
    with _datasets_path(scratch), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"`author_email` is set to None")
        ds = minari.create_dataset_from_buffers(
            dataset_id=args.dataset_id,
            buffer=buffers,
            env=env,
            eval_env=env,
            algorithm_name=_algorithm_name(args),
            author="pursuit (planners.experiments.datasets)",
            code_permalink=f"git commit {project_commit()}",
            description=_description(args),
        )
        ds.storage.update_episode_metadata(
            [
                {
                    "agent_seed": int(ep["agent_seed"]),
                    "unit": int(ep["index"]),
                    "runtime_s": float(ep["runtime_s"]),
                }
                for ep in episodes
            ],
            range(len(episodes)),
        )
    old = args.out / ".datasets-old"
    shutil.rmtree(old, ignore_errors=True)
    if root.exists():
        os.replace(root, old)
    os.replace(scratch, root)
    shutil.rmtree(old, ignore_errors=True)
    return root


def _algorithm_name(args: DatasetConfig) -> str:
    if _is_planner_level(args.role, args.level):
        p = args.planner
        return f"{args.level} {args.role} planner (K={p.K}, L={p.L}, n_candidates={p.runner_candidates})"
    return f"{args.level} {args.role}"


def _description(args: DatasetConfig) -> str:
    return (
        f"{args.episodes} episodes of the {_algorithm_name(args)} playing {args.env_id} against "
        f"the {args.opponent} {args.other_role} (T={args.T}, city {args.city}, run seed "
        f"{args.seed}); episode i resets the env with unit_seed(seed, 'episode', i) and the "
        "agent with unit_seed(seed, 'agent', i) (episode metadata 'seed' and 'agent_seed')"
    )


# -- the run --------------------------------------------------------------------------------------
def validate(args: DatasetConfig) -> Any:
    """Check what would otherwise fail inside the first unit (Minari, the dataset id, the env,
    the opponent, the agent); returns the Gym env.  Nothing is written."""
    import gymnasium as gym

    import pursuit_env  # noqa: F401

    if args.dataset:
        _require_minari()
        assert args.dataset_id is not None
        _check_dataset_id(args.dataset_id)
    _ensure_planner_opponents()
    if not args.level.startswith("bc:") and not _is_planner_level(args.role, args.level):
        from pursuit_env.opponents import available_opponents

        names = [n for n in available_opponents() if not _is_planner_level(args.role, n)]
        if args.level not in names:
            levels = ", ".join(_planner_names()[args.role])
            raise DatasetConfigError(
                f"unknown {args.role} level {args.level!r}; use a planner level ({levels}, or "
                f"an int), a named opponent ({', '.join(names)}) or bc:PATH"
            )
    if args.level.startswith("bc:") and not Path(args.level[3:]).exists():
        raise FileNotFoundError(f"no BC policy file at {args.level[3:]!r}")
    env = gym.make(args.env_id, **args.env_kwargs())
    policy = build_policy(args.role, args.level, env, args.planner_options())
    if hasattr(policy, "close"):
        policy.close()
    return env


def _episode_file(out: Path, index: int) -> Path:
    return out / "episodes" / f"episode-{index:05d}.npz"


def record_episodes(args: DatasetConfig) -> dict[str, Any]:
    """Run (or resume) the episodes of ``args`` in ``args.out``; returns ``{"ran": units run
    now, "skipped": episodes already on disk, "files": every episode file, in order}``."""
    config = args.as_dict()
    files = [_episode_file(args.out, i) for i in range(args.episodes)]
    started = any((args.out / "episodes").glob("episode-*.npz"))
    defaults = PlannerOptions().as_dict()
    check_run_config(args.out, config, ignore=RUN_KEYS_FREE, started=started, defaults=defaults)
    (args.out / "episodes").mkdir(parents=True, exist_ok=True)
    write_run_config(args.out, config)
    units = []
    for i, f in enumerate(files):
        if npz_complete(f):
            continue
        seed, agent_seed = episode_seeds(args.seed, i)
        units.append(
            (
                args.env_id,
                args.env_kwargs(),
                args.role,
                args.level,
                args.planner_options(),
                i,
                seed,
                agent_seed,
                str(f),
            )
        )
    ran = 0
    for _ in run_units(episode_unit, units, args.workers, desc="episodes"):
        ran += 1
    return {"ran": ran, "skipped": len(files) - len(units), "files": files}


def summarize_episodes(
    args: DatasetConfig, episodes: list[dict[str, np.ndarray]]
) -> dict[str, Any]:
    """Counts, returns, detection rate (an episode that terminated: the chaser detected the
    runner) with its 95% Wilson interval, and time per episode."""
    n = len(episodes)
    detected = sum(bool(ep["terminations"][-1]) for ep in episodes)
    lo, hi = wilson_interval(detected, n)
    steps = [int(len(ep["rewards"])) for ep in episodes]
    runtimes = [float(ep["runtime_s"]) for ep in episodes]
    return {
        "args": args.as_dict(),
        "env_id": args.env_id,
        "env_kwargs": args.env_kwargs(),
        "episodes": n,
        "steps": int(sum(steps)),
        "detected": detected,
        "detection_rate": detected / n if n else float("nan"),
        "wilson95": [lo, hi],
        "mean_return": float(np.mean([ep["rewards"].sum() for ep in episodes])) if n else None,
        "mean_steps": float(np.mean(steps)) if n else None,
        "runtime_s_per_episode": float(np.mean(runtimes)) if n else None,
        # the median leaves out a worker's first episode, which may include compiling kernels
        "runtime_s_median": float(np.median(runtimes)) if n else None,
        "runtime_s_total": float(np.sum(runtimes)),
        "commit": project_commit(),
    }


def record_dataset(args: DatasetConfig) -> dict[str, Any]:
    """Record (or resume) the run ``args`` and build its Minari dataset from every finished
    episode; writes ``OUT/summary.json`` and returns it (with ``ran``/``skipped`` counts and,
    with ``args.dataset``, the dataset's ``dataset_id`` and local ``datasets_path``).

    Nothing is written before the arguments, Minari, the env and the agents check out.
    """
    project_commit()
    env = validate(args)
    try:
        done = record_episodes(args)
        episodes = [load_episode(f) for f in done["files"]]
        summary = summarize_episodes(args, episodes)
        summary |= {"ran": done["ran"], "skipped": done["skipped"]}
        if args.dataset:
            root = build_minari_dataset(args, episodes, env)
            summary |= {"dataset_id": args.dataset_id, "datasets_path": str(root)}
    finally:
        env.close()
    atomic_write_json(args.out / "summary.json", summary)
    return summary
