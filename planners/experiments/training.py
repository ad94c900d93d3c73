"""PPO against a fixed opponent, or one shared policy for both roles (SuperSuit parameter
sharing): the training code behind ``scripts/train_ppo.py``, whose module docstring and
``--help`` describe the options, outputs and seeding.  :func:`train` takes the parsed options
(any object with those attributes) and returns the summary it writes to ``OUT/summary.json``.
"""

from __future__ import annotations

import importlib.util
import math
import pickle
import platform
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from planners.experiments.cli import ScriptError
from planners.experiments.storage import atomic_write_json

ROLES = ("chaser", "runner")


# -- building blocks (module level: picklable for subprocess envs) ---------------------------------
def env_options(args: Any) -> dict[str, Any]:
    """Keywords of ``pursuit_v0.parallel_env`` from the command line."""
    return {
        "city": args.city,
        "max_cycles": args.T,
        "fov_deg": args.fov,
        "view_range": args.view_range,
        "chaser_gaze": args.chaser_gaze,
        "goal_reward": args.goal_reward,
    }


def build_opponent(role: str, spec: str, args: Any) -> Any:
    """The agent playing ``role`` from a command-line spec (a string the Gym wrapper resolves
    itself for ``scripted``/``random``, else an agent object)."""
    if spec in ("scripted", "random"):
        return spec
    if spec.startswith("ppo:"):
        from planners.learned import SB3Policy

        return SB3Policy(spec[4:], device=args.device)
    from planners import make_agent

    return make_agent(
        role,  # type: ignore[arg-type]
        spec,
        city=args.city,
        K=args.K,
        L=args.L,
        n_candidates=args.n_candidates,
        max_cycles=args.T,
        fov_deg=args.fov,
        rrt_backend=getattr(args, "rrt_backend", "compiled"),
    )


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
    args: Any,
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
        venv = make_sb3_vec_env(n_envs, role, opponent=opp, **env_options(args))
        venv.seed(seed)  # world i gets seed + i, as make_vec_env seeds its envs
        filename = None
        if monitor_dir is not None:
            monitor_dir.mkdir(parents=True, exist_ok=True)
            filename = str(monitor_dir / "batched")
        return VecMonitor(venv, filename=filename)
    return make_vec_env(
        partial(make_single_env, role, opponent, env_options(args)),
        n_envs=n_envs,
        seed=seed,
        monitor_dir=str(monitor_dir) if monitor_dir is not None else None,
        wrapper_class=SuccessInfo,  # type: ignore[arg-type]
        wrapper_kwargs={"role": role},
        vec_env_cls=SubprocVecEnv if vec == "subproc" else DummyVecEnv,
    )


def make_shared_vec(args: Any, n_envs: int, seed: int, monitor_dir: Path | None, vec: str) -> Any:
    """The parameter-sharing vector env (SuperSuit), seeded through ``reset(seed=seed)``."""
    import supersuit as ss
    from stable_baselines3.common.vec_env import VecMonitor

    from pursuit_env import pursuit_v0

    venv = ss.pettingzoo_env_to_vec_env_v1(pursuit_v0.parallel_env(**env_options(args)))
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
def _opponent_role(args: Any) -> str:
    # parameter sharing evaluates the shared policy as the chaser
    learner = "chaser" if args.parameter_sharing else args.role
    return "runner" if learner == "chaser" else "chaser"


def _is_planning(role: str, spec: str) -> bool:
    if spec in ("scripted", "random") or spec.startswith("ppo:"):
        return False
    from planners.agents import parse_level

    return parse_level(role, spec) >= 1


def _import_rl() -> None:
    missing = [
        m
        for m in ("stable_baselines3", "supersuit", "torch")
        if importlib.util.find_spec(m) is None
    ]
    if missing:
        from planners.learned import RL_EXTRA_HINT

        raise ScriptError(f"train_ppo.py needs {', '.join(missing)}: {RL_EXTRA_HINT}")


def train(args: Any) -> dict[str, Any]:
    """Run the training described by ``args``; returns the summary (also in summary.json)."""
    _import_rl()
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed

    torch.set_num_threads(args.torch_threads)
    out: Path = args.out
    opp_role = _opponent_role(args)
    learner_role = "runner" if opp_role == "chaser" else "chaser"
    opponent = build_opponent(opp_role, args.opponent, args)  # validates --opponent early
    from pursuit_env import load_city

    load_city(args.city)  # a bad --city fails before anything is written
    out.mkdir(parents=True, exist_ok=True)
    vec = args.vec
    if vec == "auto":
        vec = "subproc" if args.n_envs > 1 and _is_planning(opp_role, args.opponent) else "dummy"
    config = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
    config.update(
        vec_resolved=vec,
        learner_role=learner_role,
        versions={
            "python": platform.python_version(),
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "numpy": np.__version__,
        },
    )
    atomic_write_json(out / "config.json", config)

    # SB3 and torch draw from their global generators (weights, minibatch order, action
    # sampling); this seeds them.  Our envs and opponents are seeded through reset(seed).
    set_random_seed(args.seed)
    if args.parameter_sharing:
        train_env = make_shared_vec(args, args.n_envs, args.seed, out / "monitor", vec)
    else:
        train_env = make_vec(
            args, learner_role, opponent, args.n_envs, args.seed, out / "monitor", vec
        )
    eval_env = make_vec(args, learner_role, opponent, 1, eval_seed(args.seed), None, "dummy")
    policy_kwargs: dict[str, Any] = {
        "net_arch": list(args.net_arch),
        "log_std_init": args.log_std_init,
    }
    if args.obs_scaling == "box":
        from planners.learned import box_scaler_class

        policy_kwargs["features_extractor_class"] = box_scaler_class()
    model = PPO(
        "MlpPolicy",
        train_env,
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        n_epochs=args.n_epochs,
        learning_rate=args.learning_rate,
        gamma=args.gamma,
        gae_lambda=args.gae_lambda,
        ent_coef=args.ent_coef,
        policy_kwargs=policy_kwargs,
        device=args.device,
        verbose=args.verbose,
        # no seed=...: set_random_seed above (PPO(seed=) fails on SuperSuit's vector env)
    )
    formats = ["csv"] + (["stdout"] if args.verbose else [])
    if not args.no_tensorboard and importlib.util.find_spec("tensorboard") is not None:
        formats.append("tensorboard")
    model.set_logger(configure(str(out), formats))
    progress = _progress_callback_class()(bar=not getattr(args, "no_progress", False))
    callbacks = []
    if args.eval_freq > 0:
        cb = _eval_callback_class()(
            eval_env,
            eval_seed=eval_seed(args.seed),
            report=progress,
            n_eval_episodes=args.eval_episodes,
            eval_freq=max(args.eval_freq // train_env.num_envs, 1),
            log_path=str(out),
            best_model_save_path=str(out),
            deterministic=args.eval_policy == "mean",
            verbose=args.verbose,
        )
        callbacks.append(cb)
    callbacks.append(progress)  # after the evaluation: its bar closes after the last one
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, callback=callbacks)
    train_s = time.perf_counter() - t0
    model.save(out / "model.zip")
    summary: dict[str, Any] = {
        "model": str(out / "model.zip"),
        "role": learner_role,
        "opponent": args.opponent,
        "parameter_sharing": args.parameter_sharing,
        "timesteps": int(model.num_timesteps),
        "train_seconds": train_s,
        "steps_per_second": model.num_timesteps / train_s if train_s > 0 else float("nan"),
        "vec": vec,
        "n_envs": args.n_envs,
    }
    if args.final_eval_episodes > 0:
        print(
            f"final evaluation: {args.final_eval_episodes} held-out episodes…",
            file=sys.stderr,
            flush=True,
        )
        summary["final_eval"] = evaluate(
            model,
            eval_env,
            args.final_eval_episodes,
            eval_seed(args.seed),
            deterministic=args.eval_policy == "mean",
        )
    train_env.close()
    eval_env.close()
    atomic_write_json(out / "summary.json", summary)
    return summary
