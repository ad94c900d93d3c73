#!/usr/bin/env python
"""Train a chaser or a runner with Stable-Baselines3 PPO against a planner, scripted or random
opponent, or (``--parameter-sharing``) one PPO policy for both roles through SuperSuit.

Needs the ``rl`` extra (``pip install torch==2.13.0 && pip install -e ".[rl]"``); TensorBoard
logs are written only when ``tensorboard`` is installed.

Single-agent mode (default)
    The learner plays ``--role`` through ``gymnasium.make("pursuit_env/Chaser-v0")`` (or
    ``Runner-v0``) with ``opponent=`` the other role: a planner level (chaser: naive, smart,
    smartest; runner: naive, smarter; small budgets ``-K -L --n-candidates`` by default so
    that training is not dominated by planning), ``scripted`` (the greedy agent), ``random``,
    or a saved model ``ppo:PATH.zip``.  ``--n-envs`` copies run in a ``DummyVecEnv`` or a
    ``SubprocVecEnv`` (``--vec``): every env gets its own copy of the opponent, made by
    pickling it, so planner opponents work in subprocesses too.

Parameter sharing (``--parameter-sharing``)
    One PPO policy plays both agents of ``pursuit_v0.parallel_env()``:
    ``supersuit.pettingzoo_env_to_vec_env_v1`` turns the two agents into two entries of a
    vector env and ``concat_vec_envs_v1`` stacks ``--n-envs`` copies (``--vec subproc``: in
    processes).  The observation's role flag (index 5) tells the policy which side it plays.
    ``black_death_v3`` is not used: both agents always end together in this env, and SuperSuit
    3.11's ``black_death_v3`` takes an agent as finished only when terminated *and* truncated,
    so it would step an env that has ended.  Seeding: ``PPO(seed=...)`` fails on SuperSuit's
    vector env (it calls ``env.seed``, which Gymnasium 1.x vector envs no longer have; SB3's
    ``reset(seed=...)`` on SuperSuit's SB3 wrapper fails the same way), so this script seeds
    SB3/torch with ``set_random_seed`` and the envs through the Gymnasium vector env's
    ``reset(seed=seed)`` (copy ``i`` gets ``seed + i``).  Evaluation plays the shared policy
    as the chaser against ``--opponent``.

Evaluation and logs (all in ``--out``)
    ``model.zip`` (the final model), ``best_model.zip`` (best evaluation), ``progress.csv``
    and TensorBoard event files (SB3's logger), ``monitor/`` (per-episode CSVs of the training
    envs), ``evaluations.npz`` (SB3's ``EvalCallback``), ``config.json`` and ``summary.json``
    (final evaluation).  Every ``--eval-freq`` timesteps the policy plays
    ``--eval-episodes`` episodes on held-out seeds: the same episodes at every evaluation, drawn
    from a seed that no training env uses.  ``--eval-policy sample`` (default) plays sampled
    actions, ``mean`` the policy's mean action.  ``success_rate`` is the detection
    rate for a chaser, the escape rate for a runner.

Examples::

    python scripts/train_ppo.py --role chaser --opponent naive --timesteps 200000 \\
        --n-envs 4 --seed 0 --out runs/ppo-chaser-vs-naive
    python scripts/train_ppo.py --role runner --opponent smart -K 16 -L 4 --n-envs 2 \\
        --vec subproc --timesteps 50000 --out runs/ppo-runner-vs-smart
    python scripts/train_ppo.py --parameter-sharing --n-envs 4 --timesteps 100000 \\
        --out runs/ppo-shared
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import pickle
import platform
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

ROLES = ("chaser", "runner")
OPPONENT_HELP = (
    "who plays the other role: a planner level (for a runner opponent: naive, smarter; for a "
    "chaser opponent: naive, smart, smartest; or an int level), scripted, random, or "
    "ppo:PATH.zip (default: naive)"
)


# -- building blocks (module level: picklable for subprocess envs) ---------------------------------
def env_options(args: argparse.Namespace) -> dict[str, Any]:
    """Keywords of ``pursuit_v0.parallel_env`` from the command line."""
    return {
        "city": args.city,
        "max_cycles": args.T,
        "fov_deg": args.fov,
        "view_range": args.view_range,
        "chaser_gaze": args.chaser_gaze,
        "goal_reward": args.goal_reward,
    }


def build_opponent(role: str, spec: str, args: argparse.Namespace) -> Any:
    """The agent playing ``role`` from a command-line spec (a string the Gym wrapper resolves
    itself for ``scripted``/``random``, else an agent object)."""
    if spec in ("scripted", "random"):
        return spec
    if spec.startswith("ppo:"):
        from pursuit_env.sb3_policy import SB3Policy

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
        rrt_backend=args.rrt_backend,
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


def eval_seed(seed: int) -> int:
    """The held-out evaluation seed, spawned from ``seed`` (the training envs get ``seed + i``)."""
    return int(np.random.SeedSequence([seed, 0xE1A1]).generate_state(1, np.uint32)[0])


def make_vec(
    args: argparse.Namespace,
    role: str,
    opponent: Any,
    n_envs: int,
    seed: int,
    monitor_dir: Path | None,
    vec: str,
) -> Any:
    from functools import partial

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    return make_vec_env(
        partial(make_single_env, role, opponent, env_options(args)),
        n_envs=n_envs,
        seed=seed,
        monitor_dir=str(monitor_dir) if monitor_dir is not None else None,
        wrapper_class=SuccessInfo,  # type: ignore[arg-type]
        wrapper_kwargs={"role": role},
        vec_env_cls=SubprocVecEnv if vec == "subproc" else DummyVecEnv,
    )


def make_shared_vec(
    args: argparse.Namespace, n_envs: int, seed: int, monitor_dir: Path | None, vec: str
) -> Any:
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
        plays the same held-out episodes."""

        def __init__(self, *a: Any, eval_seed: int, **kw: Any) -> None:
            super().__init__(*a, **kw)
            self.eval_seed = eval_seed

        def _init_callback(self) -> None:
            with warnings.catch_warnings():  # the SuperSuit training env is another VecEnv type
                warnings.filterwarnings("ignore", "Training and eval env are not of the same type")
                super()._init_callback()

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(self.eval_seed)
            return bool(super()._on_step())

    return HeldOutEvalCallback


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
def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    g = p.add_argument_group("what to train")
    g.add_argument(
        "--role", choices=ROLES, default="chaser", help="the learner's role (default: chaser)"
    )
    g.add_argument("--opponent", default="naive", help=OPPONENT_HELP)
    g.add_argument(
        "--parameter-sharing",
        action="store_true",
        help="one PPO for both agents of the parallel env through SuperSuit "
        "(--role is ignored; --opponent is the evaluation opponent)",
    )
    g.add_argument(
        "--timesteps",
        type=int,
        default=100_000,
        help="total env steps of training (summed over envs; default 100000)",
    )
    g.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    g.add_argument("--out", type=Path, required=True, help="output directory")
    g = p.add_argument_group("vectorization")
    g.add_argument("--n-envs", type=int, default=8, help="parallel env copies (default 8)")
    g.add_argument(
        "--vec",
        choices=["auto", "dummy", "subproc"],
        default="auto",
        help="DummyVecEnv (one process) or SubprocVecEnv; auto: subproc when --n-envs "
        "> 1 and the opponent is a planner of level >= 1, else dummy",
    )
    g = p.add_argument_group("opponent planner budget (small by default, for fast training)")
    g.add_argument(
        "-K", type=int, default=16, help="chaser particles of a planner chaser (default 16)"
    )
    g.add_argument(
        "-L",
        type=int,
        default=4,
        help="runner samples per particle of a planner chaser (default 4)",
    )
    g.add_argument(
        "--n-candidates",
        type=int,
        default=16,
        help="paths a smarter planner runner weighs (default 16)",
    )
    g = p.add_argument_group("env options (pursuit_v0.parallel_env)")
    g.add_argument("-T", type=int, default=28, help="episode length max_cycles (default 28, paper)")
    g.add_argument("--city", default="bremen", help="bundled city name or GeoJSON path")
    g.add_argument("--fov", type=float, default=45.0, help="view cone in degrees (default 45)")
    g.add_argument(
        "--view-range",
        type=float,
        default=float("inf"),
        help="detection distance (default inf, paper)",
    )
    g.add_argument(
        "--chaser-gaze",
        choices=["action", "oracle"],
        default="action",
        help="gaze rule of the env (default: action)",
    )
    g.add_argument(
        "--goal-reward",
        type=float,
        default=0.0,
        help="runner's reward on reaching its goal (default 0, paper)",
    )
    g = p.add_argument_group("PPO")
    g.add_argument(
        "--n-steps", type=int, default=256, help="rollout steps per env per update (default 256)"
    )
    g.add_argument("--batch-size", type=int, default=256, help="minibatch size (default 256)")
    g.add_argument("--n-epochs", type=int, default=10, help="epochs per update (default 10)")
    g.add_argument(
        "--learning-rate", type=float, default=3e-4, help="Adam step size (default 3e-4)"
    )
    g.add_argument("--gamma", type=float, default=0.99, help="discount (default 0.99)")
    g.add_argument("--gae-lambda", type=float, default=0.95, help="GAE lambda (default 0.95)")
    g.add_argument("--ent-coef", type=float, default=0.0, help="entropy bonus (default 0)")
    g.add_argument(
        "--log-std-init",
        type=float,
        default=-1.0,
        help="initial log std of the Gaussian policy (default -1: std 0.37; SB3's 0 puts a third "
        "of each action coordinate's samples outside [-1, 1], where they are clipped)",
    )
    g.add_argument(
        "--net-arch",
        type=int,
        nargs="+",
        default=[64, 64],
        help="hidden layer sizes of policy and value nets (default 64 64)",
    )
    g.add_argument(
        "--obs-scaling",
        choices=["box", "none"],
        default="box",
        help="box: map the observation box onto [-1, 1] inside the policy "
        "(pursuit_env.sb3_policy.BoxScaler, saved with the model); none: raw",
    )
    g.add_argument("--device", default="cpu", help="torch device (default cpu)")
    g.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch CPU threads (default 1: for these tiny nets more threads only "
        "contend with the envs; we measured a 10x slowdown on 2 busy cores)",
    )
    g = p.add_argument_group("evaluation and logging")
    g.add_argument(
        "--eval-freq",
        type=int,
        default=10_000,
        help="evaluate every this many timesteps (0: never; default 10000)",
    )
    g.add_argument(
        "--eval-episodes",
        type=int,
        default=50,
        help="held-out episodes per evaluation (default 50)",
    )
    g.add_argument(
        "--eval-policy",
        choices=["sample", "mean"],
        default="sample",
        help="evaluate with sampled actions (the policy PPO trains; default) or with the mean "
        "action (SB3's deterministic=True). Against the naive runner the sampled policy "
        "detected more at 100k steps: a fixed gaze per position and time sees less",
    )
    g.add_argument(
        "--final-eval-episodes",
        type=int,
        default=None,
        help="held-out episodes of the final evaluation in summary.json "
        "(default: --eval-episodes; 0: none)",
    )
    g.add_argument("--no-tensorboard", action="store_true", help="do not write TensorBoard logs")
    g.add_argument("--verbose", type=int, default=0, choices=[0, 1, 2], help="SB3 verbosity")
    p.add_argument(
        "--rrt-backend", choices=("compiled", "ompl"), default="compiled",
        help="RRT path sampler: compiled kernel (default) or OMPL's RRT (the reference)",
    )  # fmt: skip
    args = p.parse_args(argv)
    for name in (
        "timesteps",
        "n_envs",
        "n_steps",
        "batch_size",
        "n_epochs",
        "K",
        "L",
        "n_candidates",
        "T",
        "torch_threads",
    ):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1")
    if args.eval_freq < 0 or args.eval_episodes < 1:
        p.error("--eval-freq must be >= 0 and --eval-episodes >= 1")
    if args.final_eval_episodes is None:
        args.final_eval_episodes = args.eval_episodes
    return args


def _opponent_role(args: argparse.Namespace) -> str:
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
        from pursuit_env.sb3_policy import RL_EXTRA_HINT

        raise SystemExit(f"train_ppo.py needs {', '.join(missing)}: {RL_EXTRA_HINT}")


def train(args: argparse.Namespace) -> dict[str, Any]:
    """Run the training described by ``args``; returns the summary (also in summary.json)."""
    _import_rl()
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed

    torch.set_num_threads(args.torch_threads)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    opp_role = _opponent_role(args)
    learner_role = "runner" if opp_role == "chaser" else "chaser"
    opponent = build_opponent(opp_role, args.opponent, args)  # validates --opponent early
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
    (out / "config.json").write_text(json.dumps(config, indent=2))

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
        from pursuit_env.sb3_policy import box_scaler_class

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
    callbacks = []
    if args.eval_freq > 0:
        cb = _eval_callback_class()(
            eval_env,
            eval_seed=eval_seed(args.seed),
            n_eval_episodes=args.eval_episodes,
            eval_freq=max(args.eval_freq // train_env.num_envs, 1),
            log_path=str(out),
            best_model_save_path=str(out),
            deterministic=args.eval_policy == "mean",
            verbose=args.verbose,
        )
        callbacks.append(cb)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, callback=callbacks or None)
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
        summary["final_eval"] = evaluate(
            model,
            eval_env,
            args.final_eval_episodes,
            eval_seed(args.seed),
            deterministic=args.eval_policy == "mean",
        )
    train_env.close()
    eval_env.close()
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    summary = train(args)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
