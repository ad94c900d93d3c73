#!/usr/bin/env python
"""Train a chaser or a runner with Stable-Baselines3 PPO against a planner, scripted or random
opponent, or (``--parameter-sharing``) one PPO policy for both roles through SuperSuit.

Needs the ``rl`` extra (``pip install torch==2.13.0 && pip install -e ".[rl]"``); TensorBoard
logs are written only when ``tensorboard`` is installed.

Single-agent mode (default)
    The learner plays ``--role`` through ``gymnasium.make("pursuit_env/Chaser-v0")`` (or
    ``Runner-v0``) with ``opponent=`` the other role: a planner level (chaser: naive, smart,
    smartest; runner: naive, smarter, smartest; with the planner options ``-K -L
    --runner-candidates -M --inner-M --alpha``, whose defaults are every script's, the paper's
    budget: pass ``-K 16 -L 4 --runner-candidates 16``, the Gym opponents' RL budget, so that
    training is not dominated by planning), ``scripted`` (the greedy agent), ``random``, or a
    saved model ``ppo:PATH.zip`` (``ppo-sample:PATH.zip``: its sampled actions).  ``--n-envs`` copies run in a ``DummyVecEnv`` or a
    ``SubprocVecEnv`` (``--vec``): every env gets its own copy of the opponent, made by
    pickling it, so planner opponents work in subprocesses too.  ``--vec batched`` steps all
    ``--n-envs`` worlds in one compiled call (``pursuit_env.vector``; bit-identical to the
    single envs), the fastest choice against ``scripted``/``random`` opponents.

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
    ``model.zip`` (the final model), ``best_model.zip`` (the model at its best evaluation),
    ``progress.csv`` and TensorBoard event files (SB3's logger), ``monitor/`` (per-episode CSVs
    of the training envs), ``evaluations.npz`` (SB3's ``EvalCallback``: every evaluation's
    rewards, lengths and successes), ``config.json`` and ``summary.json`` (final evaluation).
    Every ``--eval-freq`` timesteps the policy plays ``--eval-episodes`` episodes on held-out
    seeds: the same episodes at every evaluation, drawn from a seed that no training env uses.
    A run shorter than ``--eval-freq`` is evaluated once, at its end, so ``best_model.zip`` and
    ``evaluations.npz`` are always written, except with ``--eval-freq 0`` (no evaluations).  ``--eval-policy sample`` (default) plays sampled
    actions, ``mean`` the policy's mean action.  ``success_rate`` is the detection
    rate for a chaser, the escape rate for a runner.

Progress (stderr)
    A bar of the timesteps (``--no-progress``: none), one line per evaluation (its mean
    reward and success rate, and whether it is the best so far) and a line when the final
    evaluation starts; the JSON summary is printed on stdout at the end.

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
import json
import sys
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any

from planners.experiments.cli import (
    add_agent_flags,
    add_debug_flag,
    add_deprecated_alias,
    checked,
    planner_options,
    run_cli,
)
from planners.experiments.training import (
    ROLES,
    EnvOptions,
    EvalOptions,
    PPOOptions,
    TrainConfig,
    train,
)

OPPONENT_HELP = (
    "who plays the other role: a planner level (for a runner opponent: naive, smarter, smartest; for a "
    "chaser opponent: naive, smart, smartest; or an int level), scripted, random, or "
    "ppo:PATH.zip / ppo-sample:PATH.zip (default: naive)"
)


def _defaults(cls: Any) -> dict[str, Any]:
    """The defaults of a config dataclass's fields (their one home)."""
    return {f.name: f.default for f in fields(cls) if f.default is not MISSING}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    run, env, ppo, ev = (_defaults(c) for c in (TrainConfig, EnvOptions, PPOOptions, EvalOptions))
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    g = p.add_argument_group("what to train")
    g.add_argument(
        "--role", choices=ROLES, default=run["role"], help="the learner's role (default: chaser)"
    )
    g.add_argument("--opponent", default=run["opponent"], help=OPPONENT_HELP)
    g.add_argument(
        "--parameter-sharing",
        action="store_true",
        help="one PPO for both agents of the parallel env through SuperSuit "
        "(--role is ignored; --opponent is the evaluation opponent)",
    )
    g.add_argument(
        "--timesteps",
        type=int,
        default=run["timesteps"],
        help="total env steps of training (summed over envs; default %(default)s)",
    )
    g.add_argument("--seed", type=int, default=run["seed"], help="seed of the run (default 0)")
    g.add_argument("--out", type=Path, required=True, help="output directory")
    g = p.add_argument_group("vectorization")
    g.add_argument(
        "--n-envs",
        type=int,
        default=run["n_envs"],
        help="parallel env copies (default %(default)s)",
    )
    g.add_argument(
        "--vec",
        choices=["auto", "dummy", "subproc", "batched"],
        default=run["vec"],
        help="DummyVecEnv (one process), SubprocVecEnv, or batched: pursuit_v0.vector_env's "
        "worlds in one compiled step (pursuit_env.vector.make_sb3_vec_env; scripted/random "
        "opponents batched, planners called per world); auto: subproc when --n-envs > 1 and "
        "the opponent is a planner of level >= 1, else dummy",
    )
    g = p.add_argument_group(
        "opponent planner options (every script's defaults; -K 16 -L 4 --runner-candidates 16 "
        "for fast training)"
    )
    add_agent_flags(g)
    add_deprecated_alias(g, "--n-candidates", "--runner-candidates", "runner_candidates", int)
    g = p.add_argument_group("env options (pursuit_v0.parallel_env)")
    g.add_argument(
        "-T",
        type=int,
        default=env["T"],
        help="episode length max_cycles (default %(default)s, paper)",
    )
    g.add_argument("--city", default=env["city"], help="bundled city name or GeoJSON path")
    g.add_argument(
        "--fov", type=float, default=env["fov"], help="view cone in degrees (default %(default)s)"
    )
    g.add_argument(
        "--view-range",
        type=float,
        default=env["view_range"],
        help="detection distance (default inf, paper)",
    )
    g.add_argument(
        "--chaser-gaze",
        choices=["action", "oracle"],
        default=env["chaser_gaze"],
        help="gaze rule of the env (default: action)",
    )
    g.add_argument(
        "--goal-reward",
        type=float,
        default=env["goal_reward"],
        help="runner's reward on reaching its goal (default 0, paper)",
    )
    g = p.add_argument_group("PPO")
    g.add_argument(
        "--n-steps",
        type=int,
        default=ppo["n_steps"],
        help="rollout steps per env per update (default %(default)s)",
    )
    g.add_argument(
        "--batch-size",
        type=int,
        default=ppo["batch_size"],
        help="minibatch size (default %(default)s)",
    )
    g.add_argument(
        "--n-epochs",
        type=int,
        default=ppo["n_epochs"],
        help="epochs per update (default %(default)s)",
    )
    g.add_argument(
        "--learning-rate",
        type=float,
        default=ppo["learning_rate"],
        help="Adam step size (default %(default)s)",
    )
    g.add_argument(
        "--gamma", type=float, default=ppo["gamma"], help="discount (default %(default)s)"
    )
    g.add_argument(
        "--gae-lambda",
        type=float,
        default=ppo["gae_lambda"],
        help="GAE lambda (default %(default)s)",
    )
    g.add_argument(
        "--ent-coef",
        type=float,
        default=ppo["ent_coef"],
        help="entropy bonus (default %(default)s)",
    )
    g.add_argument(
        "--log-std-init",
        type=float,
        default=ppo["log_std_init"],
        help="initial log std of the Gaussian policy (default -1: std 0.37; SB3's 0 puts a third "
        "of each action coordinate's samples outside [-1, 1], where they are clipped)",
    )
    g.add_argument(
        "--net-arch",
        type=int,
        nargs="+",
        default=list(ppo["net_arch"]),
        help="hidden layer sizes of policy and value nets (default 64 64)",
    )
    g.add_argument(
        "--obs-scaling",
        choices=["box", "none"],
        default=ppo["obs_scaling"],
        help="box: map the observation box onto [-1, 1] inside the policy "
        "(planners.learned.BoxScaler, saved with the model); none: raw",
    )
    g.add_argument("--device", default=ppo["device"], help="torch device (default cpu)")
    g.add_argument(
        "--torch-threads",
        type=int,
        default=ppo["torch_threads"],
        help="torch CPU threads (default 1: for these tiny nets more threads only "
        "contend with the envs)",
    )
    g = p.add_argument_group("evaluation and logging")
    g.add_argument(
        "--eval-freq",
        type=int,
        default=ev["eval_freq"],
        help="evaluate every this many timesteps (0: never; default %(default)s)",
    )
    g.add_argument(
        "--eval-episodes",
        type=int,
        default=ev["eval_episodes"],
        help="held-out episodes per evaluation (default %(default)s)",
    )
    g.add_argument(
        "--eval-policy",
        choices=["sample", "mean"],
        default=ev["eval_policy"],
        help="evaluate with sampled actions (the policy PPO trains; default) or with the mean "
        "action (SB3's deterministic=True). Against the naive runner the sampled policy "
        "detected more at 100k steps: a fixed gaze per position and time sees less",
    )
    g.add_argument(
        "--final-eval-episodes",
        type=int,
        default=ev["final_eval_episodes"],
        help="held-out episodes of the final evaluation in summary.json "
        "(default: --eval-episodes; 0: none)",
    )
    g.add_argument("--no-tensorboard", action="store_true", help="do not write TensorBoard logs")
    g.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar on stderr (the line per evaluation stays)",
    )
    g.add_argument(
        "--verbose", type=int, default=ppo["verbose"], choices=[0, 1, 2], help="SB3 verbosity"
    )
    add_debug_flag(p)
    args = p.parse_args(argv)
    args.config = checked(p, args, lambda: config_of(args))
    return args


def config_of(args: argparse.Namespace) -> TrainConfig:
    """The run's :class:`TrainConfig` from the parsed flags (the library checks the values)."""
    return TrainConfig(
        out=args.out,
        role=args.role,
        opponent=args.opponent,
        parameter_sharing=args.parameter_sharing,
        timesteps=args.timesteps,
        seed=args.seed,
        n_envs=args.n_envs,
        vec=args.vec,
        tensorboard=not args.no_tensorboard,
        progress=not args.no_progress,
        planner=planner_options(args),
        env=EnvOptions(
            city=args.city,
            T=args.T,
            fov=args.fov,
            view_range=args.view_range,
            chaser_gaze=args.chaser_gaze,
            goal_reward=args.goal_reward,
        ),
        ppo=PPOOptions(
            n_steps=args.n_steps,
            batch_size=args.batch_size,
            n_epochs=args.n_epochs,
            learning_rate=args.learning_rate,
            gamma=args.gamma,
            gae_lambda=args.gae_lambda,
            ent_coef=args.ent_coef,
            log_std_init=args.log_std_init,
            net_arch=tuple(args.net_arch),
            obs_scaling=args.obs_scaling,
            device=args.device,
            torch_threads=args.torch_threads,
            verbose=args.verbose,
        ),
        eval=EvalOptions(
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            eval_policy=args.eval_policy,
            final_eval_episodes=args.final_eval_episodes,
        ),
    )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    summary = train(args.config)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
