"""PPO against a fixed opponent, or one shared policy for both roles (SuperSuit parameter
sharing): the training code behind ``scripts/train_ppo.py``, whose module docstring and
``--help`` describe the options, outputs and seeding.  :func:`train` takes a
:class:`TrainConfig` (frozen, validated: the run, the opponent's planner options
:class:`~planners.experiments.options.PlannerOptions`, the env's :class:`EnvOptions`, PPO's
:class:`PPOOptions` and the evaluation's :class:`EvalOptions`) and returns the summary it
writes to ``OUT/summary.json``.
"""

from __future__ import annotations

import importlib.util
import math
import pickle
import platform
import sys
import time
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from planners.experiments.cli import ScriptError
from planners.experiments.options import (
    AgentSpec,
    OptionError,
    PlannerOptions,
    build_agent,
    check_count,
    check_number,
    check_one_of,
)
from planners.experiments.storage import atomic_write_json
from pursuit_env.config import DEFAULT_FOV_DEG, DEFAULT_MAX_CYCLES, EnvConfig

__all__ = [
    "ROLES",
    "OPPONENT_KINDS",
    "EnvOptions",
    "EvalOptions",
    "PPOOptions",
    "TrainConfig",
    "build_opponent",
    "train",
]

ROLES = ("chaser", "runner")
OPPONENT_KINDS = ("planner", "named", "ppo", "ppo-sample")
"""The opponent specs training plays against (:class:`~planners.experiments.options.AgentSpec`)."""


# -- the config --------------------------------------------------------------------------------
@dataclass(frozen=True)
class EnvOptions:
    """The env of training: keywords of ``pursuit_v0.parallel_env`` (checked by the env's own
    :class:`~pursuit_env.config.EnvConfig` when the run starts)."""

    city: str = "bremen"
    T: int = DEFAULT_MAX_CYCLES
    fov: float = DEFAULT_FOV_DEG
    view_range: float = math.inf
    chaser_gaze: str = "action"
    goal_reward: float = 0.0

    def __post_init__(self) -> None:
        check_count("T", self.T)
        check_one_of("chaser_gaze", self.chaser_gaze, ("action", "oracle"))

    def kwargs(self) -> dict[str, Any]:
        """Keywords of ``pursuit_v0.parallel_env``."""
        return {
            "city": self.city,
            "max_cycles": self.T,
            "fov_deg": self.fov,
            "view_range": self.view_range,
            "chaser_gaze": self.chaser_gaze,
            "goal_reward": self.goal_reward,
        }


@dataclass(frozen=True)
class PPOOptions:
    """Stable-Baselines3 PPO's settings (``obs_scaling="box"``: the observation box mapped onto
    [-1, 1] inside the policy, :func:`planners.learned.box_scaler_class`)."""

    n_steps: int = 256
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    ent_coef: float = 0.0
    log_std_init: float = -1.0
    net_arch: tuple[int, ...] = (64, 64)
    obs_scaling: str = "box"
    device: str = "cpu"
    torch_threads: int = 1
    verbose: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "net_arch", tuple(self.net_arch))
        for name in ("n_steps", "batch_size", "n_epochs", "torch_threads"):
            check_count(name, getattr(self, name))
        if not self.net_arch:
            raise OptionError("net_arch", "one or more layer sizes", list(self.net_arch))
        for size in self.net_arch:
            check_count("net_arch", size)
        check_number("learning_rate", self.learning_rate)
        check_number("ent_coef", self.ent_coef)
        check_one_of("obs_scaling", self.obs_scaling, ("box", "none"))
        check_one_of("verbose", self.verbose, (0, 1, 2))


@dataclass(frozen=True)
class EvalOptions:
    """Evaluations on held-out seeds: every ``eval_freq`` timesteps (0: never)
    ``eval_episodes`` episodes, and ``final_eval_episodes`` at the end (None: as many as
    ``eval_episodes``; 0: none); ``eval_policy`` ``"sample"`` plays sampled actions,
    ``"mean"`` the policy's mean action."""

    eval_freq: int = 10_000
    eval_episodes: int = 50
    eval_policy: str = "sample"
    final_eval_episodes: int | None = None

    def __post_init__(self) -> None:
        check_count("eval_freq", self.eval_freq, low=0)
        check_count("eval_episodes", self.eval_episodes)
        if self.final_eval_episodes is None:
            object.__setattr__(self, "final_eval_episodes", self.eval_episodes)
        check_count("final_eval_episodes", self.final_eval_episodes, low=0)
        check_one_of("eval_policy", self.eval_policy, ("sample", "mean"))

    @property
    def deterministic(self) -> bool:
        return self.eval_policy == "mean"


@dataclass(frozen=True)
class TrainConfig:
    """One training run (the options of ``scripts/train_ppo.py``): the learner's ``role``
    against ``opponent`` (a spec of :class:`~planners.experiments.options.AgentSpec`: a planner
    level built with ``planner``, ``scripted``, ``random``, ``ppo:PATH``), or with
    ``parameter_sharing`` one policy for both roles (``opponent``: the evaluation's).  Invalid
    values raise :class:`~planners.experiments.options.OptionError` (or another
    ``ValueError``) naming the field."""

    out: Path
    role: str = "chaser"
    opponent: str = "naive"
    parameter_sharing: bool = False
    timesteps: int = 100_000
    seed: int = 0
    n_envs: int = 8
    vec: str = "auto"
    tensorboard: bool = True
    progress: bool = True
    planner: PlannerOptions = field(default_factory=PlannerOptions)
    env: EnvOptions = field(default_factory=EnvOptions)
    ppo: PPOOptions = field(default_factory=PPOOptions)
    eval: EvalOptions = field(default_factory=EvalOptions)

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        check_one_of("role", self.role, ROLES)
        check_one_of("vec", self.vec, ("auto", "dummy", "subproc", "batched"))
        for name in ("timesteps", "n_envs"):
            check_count(name, getattr(self, name))
        for name, kind in (
            ("planner", PlannerOptions),
            ("env", EnvOptions),
            ("ppo", PPOOptions),
            ("eval", EvalOptions),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if self.parameter_sharing and self.vec == "batched":
            raise ValueError(
                "vec 'batched' trains one role; it does not combine with parameter sharing"
            )
        self.opponent_spec()  # the opponent parses

    @property
    def opponent_role(self) -> str:
        """The opponent's role (parameter sharing evaluates the shared policy as the chaser)."""
        learner = "chaser" if self.parameter_sharing else self.role
        return "runner" if learner == "chaser" else "chaser"

    @property
    def learner_role(self) -> str:
        return "runner" if self.opponent_role == "chaser" else "chaser"

    def opponent_spec(self) -> AgentSpec:
        return AgentSpec.parse(self.opponent_role, self.opponent, OPPONENT_KINDS)

    def as_dict(self) -> dict[str, Any]:
        """The run's options, flat (its ``config.json``)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("planner", "env", "ppo", "eval"):
                out.update({g.name: getattr(value, g.name) for g in fields(value)})
            else:
                out[f.name] = str(value) if isinstance(value, Path) else value
        return out


# -- building blocks (module level: picklable for subprocess envs) ---------------------------------
def env_options(env: EnvOptions) -> dict[str, Any]:
    """Keywords of ``pursuit_v0.parallel_env`` of the run's env."""
    return env.kwargs()


def build_opponent(config: TrainConfig) -> Any:
    """The agent playing the opponent's role: a string the Gym wrapper resolves itself for
    ``scripted``/``random``, else an agent object (a planner with the run's planner options,
    horizon and cone; a saved model on the run's torch device)."""
    spec = config.opponent_spec()
    if spec.kind == "named":
        return spec.spec
    options = {
        **config.planner.agent_kwargs(),
        "max_cycles": config.env.T,
        "fov_deg": config.env.fov,
    }
    return build_agent(spec, config.env.city, options, device=config.ppo.device)


class SuccessInfo(gym.Wrapper):  # type: ignore[misc]
    """Adds ``info["is_success"]`` at the end of an episode (detection for a chaser, escape for
    a runner), which SB3's ``EvalCallback`` logs as ``eval/success_rate``."""

    def __init__(self, env: gym.Env, role: str) -> None:
        super().__init__(env)
        self.role = role

    def step(self, action: Any) -> Any:
        obs, rew, term, trunc, info = self.env.step(action)
        if term or trunc:
            detected = bool(info.get("detected", False))
            info = dict(info, is_success=detected if self.role == "chaser" else not detected)
        return obs, rew, term, trunc, info


def make_single_env(role: str, opponent: Any, options: dict[str, Any]) -> Any:
    """One learner env: ``gymnasium.make(<role id>, opponent=<a fresh copy of opponent>)``.

    The copy (a pickle round trip) gives every env of a vector env its own opponent state; in a
    ``SubprocVecEnv`` this function and the opponent are pickled to the worker process.
    """
    import pursuit_env  # noqa: F401  (registers the ids in this process)
    from pursuit_env.wrappers import ENV_IDS

    opp = opponent if isinstance(opponent, str) else pickle.loads(pickle.dumps(opponent))
    return gym.make(ENV_IDS[role], opponent=opp, **options)


def _opponent_copy(opponent: Any, index: int) -> Any:
    """World ``index``'s own copy of an opponent object (the batched env's per-world agents)."""
    return pickle.loads(pickle.dumps(opponent))


def eval_seed(seed: int) -> int:
    """The held-out evaluation seed, spawned from ``seed`` (the training envs get ``seed + i``)."""
    return int(np.random.SeedSequence([seed, 0xE1A1]).generate_state(1, np.uint32)[0])


def make_vec(
    env: EnvOptions,
    role: str,
    opponent: Any,
    n_envs: int,
    seed: int,
    monitor_dir: Path | None,
    vec: str,
) -> Any:
    from functools import partial

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if vec == "batched":  # all worlds in one compiled step, bit-identical to the single envs
        from pursuit_env.vector import make_sb3_vec_env

        opp = opponent if isinstance(opponent, str) else partial(_opponent_copy, opponent)
        venv = make_sb3_vec_env(n_envs, role, opponent=opp, **env.kwargs())
        venv.seed(seed)  # world i gets seed + i, as make_vec_env seeds its envs
        filename = None
        if monitor_dir is not None:
            monitor_dir.mkdir(parents=True, exist_ok=True)
            filename = str(monitor_dir / "batched")
        return VecMonitor(venv, filename=filename)
    return make_vec_env(
        partial(make_single_env, role, opponent, env.kwargs()),
        n_envs=n_envs,
        seed=seed,
        monitor_dir=str(monitor_dir) if monitor_dir is not None else None,
        wrapper_class=SuccessInfo,  # type: ignore[arg-type]
        wrapper_kwargs={"role": role},
        vec_env_cls=SubprocVecEnv if vec == "subproc" else DummyVecEnv,
    )


def make_shared_vec(
    env: EnvOptions, n_envs: int, seed: int, monitor_dir: Path | None, vec: str
) -> Any:
    """The parameter-sharing vector env (SuperSuit), seeded through ``reset(seed=seed)``."""
    import supersuit as ss
    from stable_baselines3.common.vec_env import VecMonitor

    from pursuit_env import pursuit_v0

    venv = ss.pettingzoo_env_to_vec_env_v1(pursuit_v0.parallel_env(**env.kwargs()))
    num_cpus = n_envs if vec == "subproc" else 0
    venv = ss.concat_vec_envs_v1(venv, n_envs, num_cpus=num_cpus, base_class="stable_baselines3")
    # PPO(seed=...) and SB3VecEnvWrapper.reset(seed=...) both call the Gymnasium vector env's
    # missing .seed(); seed its reset instead (copy i gets seed + i).  Later resets (PPO.learn
    # calls reset() once) draw from these seeded generators, so the run is reproducible.
    venv.venv.reset(seed=seed)
    filename = None
    if monitor_dir is not None:
        monitor_dir.mkdir(parents=True, exist_ok=True)
        filename = str(monitor_dir / "shared")
    with warnings.catch_warnings():
        # SuperSuit's concatenated env has no get_attr("render_mode"): SB3 warns, uses None
        warnings.filterwarnings("ignore", "The `render_mode` attribute is not defined")
        return VecMonitor(venv, filename=filename)


def _eval_callback_class() -> Any:
    from stable_baselines3.common.callbacks import EvalCallback

    class HeldOutEvalCallback(EvalCallback):  # type: ignore[misc]
        """``EvalCallback`` that re-seeds the eval env before every evaluation, so each one
        plays the same held-out episodes; tells ``report`` (a :func:`_progress_callback_class`
        callback) when it evaluates; and evaluates once at the end of a run that ended before
        its first evaluation was due (so a short run too writes ``best_model.zip`` and
        ``evaluations.npz``)."""

        def __init__(self, *a: Any, eval_seed: int, report: Any = None, **kw: Any) -> None:
            super().__init__(*a, **kw)
            self.eval_seed = eval_seed
            self.report = report
            self.evaluations_done = 0

        def _init_callback(self) -> None:
            with warnings.catch_warnings():  # the SuperSuit training env is another VecEnv type
                warnings.filterwarnings("ignore", "Training and eval env are not of the same type")
                super()._init_callback()

        def _on_step(self) -> bool:
            due = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            best = self.best_mean_reward
            if due:
                self.eval_env.seed(self.eval_seed)
                if self.report is not None:
                    self.report.evaluating()
            keep_going = bool(super()._on_step())
            if due:
                self.evaluations_done += 1
                if self.report is not None:
                    self.report.evaluated(self, new_best=self.best_mean_reward > best)
            return keep_going

        def _on_training_end(self) -> None:
            if self.eval_freq > 0 and self.evaluations_done == 0:
                every = self.eval_freq
                self.eval_freq = max(self.n_calls, 1)  # due now
                try:
                    self._on_step()
                finally:
                    self.eval_freq = every
            super()._on_training_end()

    return HeldOutEvalCallback


def _progress_callback_class() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class TrainingProgress(BaseCallback):  # type: ignore[misc]
        """Progress on stderr: a tqdm bar of the timesteps (``bar=False`` or no tqdm: none)
        and one line per evaluation (from :func:`_eval_callback_class`'s callback)."""

        def __init__(self, bar: bool = True) -> None:
            super().__init__(verbose=0)
            self.want_bar = bar
            self.bar: Any = None

        def _on_training_start(self) -> None:
            if not self.want_bar:
                return
            try:
                from tqdm import tqdm
            except ImportError:  # pragma: no cover - tqdm is in the plot/dev extras
                return
            start = int(self.model.num_timesteps)
            total = int(self.locals.get("total_timesteps", start))
            per = int(getattr(self.model, "n_steps", 1)) * int(self.training_env.num_envs)
            total = start + math.ceil(max(total - start, 0) / per) * per  # whole rollouts
            self.bar = tqdm(
                total=total,
                initial=start,
                desc="training",
                unit="step",
                file=sys.stderr,
                mininterval=1.0,
                dynamic_ncols=True,
            )

        def _on_step(self) -> bool:
            if self.bar is not None:
                self.bar.update(int(self.num_timesteps) - self.bar.n)
            return True

        def say(self, text: str) -> None:
            if self.bar is not None:
                self.bar.write(text, file=sys.stderr)
            else:
                print(text, file=sys.stderr, flush=True)

        def evaluating(self) -> None:
            if self.bar is not None:
                self.bar.update(int(self.model.num_timesteps) - self.bar.n)
                self.bar.set_postfix_str("evaluating…", refresh=True)

        def evaluated(self, cb: Any, new_best: bool) -> None:
            successes = list(cb._is_success_buffer)
            rate = (
                f", success {sum(successes)}/{len(successes)} "
                f"({sum(successes) / len(successes):.0%})"
                if successes
                else ""
            )
            self.say(
                f"evaluation {cb.evaluations_done} at {cb.num_timesteps} timesteps: "
                f"mean reward {cb.last_mean_reward:+.3f} over {cb.n_eval_episodes} held-out "
                f"episodes{rate}" + (" (best so far: best_model.zip)" if new_best else "")
            )
            if self.bar is not None:
                self.bar.set_postfix_str(f"last eval {cb.last_mean_reward:+.3f}", refresh=True)

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.update(int(self.num_timesteps) - self.bar.n)
                self.bar.close()
                self.bar = None

    return TrainingProgress


def evaluate(
    model: Any, env: Any, n_episodes: int, seed: int, deterministic: bool
) -> dict[str, Any]:
    """Evaluation on ``n_episodes`` held-out episodes (the policy's mean action when
    ``deterministic``, else sampled actions)."""
    from stable_baselines3.common.evaluation import evaluate_policy

    successes: list[bool] = []

    def on_step(locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        if locals_["done"]:
            successes.append(bool(locals_["info"].get("is_success", False)))

    env.seed(seed)
    rewards, lengths = evaluate_policy(
        model,
        env,
        n_eval_episodes=n_episodes,
        deterministic=deterministic,
        return_episode_rewards=True,
        callback=on_step,
    )
    assert isinstance(rewards, list) and isinstance(lengths, list)  # return_episode_rewards
    return {
        "episodes": len(rewards),
        "mean_reward": float(np.mean(rewards)),
        "mean_length": float(np.mean(lengths)),
        "success_rate": float(np.mean(successes)) if successes else float("nan"),
        "successes": int(sum(successes)),
    }


# -- the run -----------------------------------------------------------------------------------
def _is_planning(spec: AgentSpec) -> bool:
    """Is the opponent a planner that plans (level >= 1)?"""
    return spec.plans and int(spec.level or 0) >= 1


def _import_rl() -> None:
    missing = [
        m
        for m in ("stable_baselines3", "supersuit", "torch")
        if importlib.util.find_spec(m) is None
    ]
    if missing:
        from planners.learned import RL_EXTRA_HINT

        raise ScriptError(f"train_ppo.py needs {', '.join(missing)}: {RL_EXTRA_HINT}")


def train(config: TrainConfig) -> dict[str, Any]:
    """Run the training described by ``config``; returns the summary (also in summary.json)."""
    _import_rl()
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed

    ppo, ev, env = config.ppo, config.eval, config.env
    torch.set_num_threads(ppo.torch_threads)
    out: Path = config.out
    learner_role = config.learner_role
    opponent = build_opponent(config)  # validates the opponent early
    EnvConfig(**env.kwargs())  # a bad --city or env option fails before anything is written
    out.mkdir(parents=True, exist_ok=True)
    vec = config.vec
    if vec == "auto":
        planning = _is_planning(config.opponent_spec())
        vec = "subproc" if config.n_envs > 1 and planning else "dummy"
    record = config.as_dict()
    record.update(
        vec_resolved=vec,
        learner_role=learner_role,
        versions={
            "python": platform.python_version(),
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "numpy": np.__version__,
        },
    )
    atomic_write_json(out / "config.json", record)

    # SB3 and torch draw from their global generators (weights, minibatch order, action
    # sampling); this seeds them.  Our envs and opponents are seeded through reset(seed).
    set_random_seed(config.seed)
    if config.parameter_sharing:
        train_env = make_shared_vec(env, config.n_envs, config.seed, out / "monitor", vec)
    else:
        train_env = make_vec(
            env, learner_role, opponent, config.n_envs, config.seed, out / "monitor", vec
        )
    eval_env = make_vec(env, learner_role, opponent, 1, eval_seed(config.seed), None, "dummy")
    policy_kwargs: dict[str, Any] = {
        "net_arch": list(ppo.net_arch),
        "log_std_init": ppo.log_std_init,
    }
    if ppo.obs_scaling == "box":
        from planners.learned import box_scaler_class

        policy_kwargs["features_extractor_class"] = box_scaler_class()
    model = PPO(
        "MlpPolicy",
        train_env,
        n_steps=ppo.n_steps,
        batch_size=ppo.batch_size,
        n_epochs=ppo.n_epochs,
        learning_rate=ppo.learning_rate,
        gamma=ppo.gamma,
        gae_lambda=ppo.gae_lambda,
        ent_coef=ppo.ent_coef,
        policy_kwargs=policy_kwargs,
        device=ppo.device,
        verbose=ppo.verbose,
        # no seed=...: set_random_seed above (PPO(seed=) fails on SuperSuit's vector env)
    )
    formats = ["csv"] + (["stdout"] if ppo.verbose else [])
    if config.tensorboard and importlib.util.find_spec("tensorboard") is not None:
        formats.append("tensorboard")
    model.set_logger(configure(str(out), formats))
    progress = _progress_callback_class()(bar=config.progress)
    callbacks = []
    if ev.eval_freq > 0:
        cb = _eval_callback_class()(
            eval_env,
            eval_seed=eval_seed(config.seed),
            report=progress,
            n_eval_episodes=ev.eval_episodes,
            eval_freq=max(ev.eval_freq // train_env.num_envs, 1),
            log_path=str(out),
            best_model_save_path=str(out),
            deterministic=ev.deterministic,
            verbose=ppo.verbose,
        )
        callbacks.append(cb)
    callbacks.append(progress)  # after the evaluation: its bar closes after the last one
    t0 = time.perf_counter()
    model.learn(total_timesteps=config.timesteps, callback=callbacks)
    train_s = time.perf_counter() - t0
    model.save(out / "model.zip")
    summary: dict[str, Any] = {
        "model": str(out / "model.zip"),
        "role": learner_role,
        "opponent": config.opponent,
        "parameter_sharing": config.parameter_sharing,
        "timesteps": int(model.num_timesteps),
        "train_seconds": train_s,
        "steps_per_second": model.num_timesteps / train_s if train_s > 0 else float("nan"),
        "vec": vec,
        "n_envs": config.n_envs,
    }
    final = int(ev.final_eval_episodes or 0)
    if final > 0:
        print(f"final evaluation: {final} held-out episodes…", file=sys.stderr, flush=True)
        summary["final_eval"] = evaluate(
            model, eval_env, final, eval_seed(config.seed), deterministic=ev.deterministic
        )
    train_env.close()
    eval_env.close()
    atomic_write_json(out / "summary.json", summary)
    return summary
