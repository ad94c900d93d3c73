#!/usr/bin/env python
"""Train a chaser or a runner with Stable-Baselines3 PPO against a planner, scripted or random
opponent, or (``--parameter-sharing``) one PPO policy for both roles through SuperSuit.

Needs the ``rl`` extra (``pip install torch==2.13.0 && pip install -e ".[rl]"``); TensorBoard
logs are written only when ``tensorboard`` is installed.

Single-agent mode (default)
    The learner plays ``--role`` through ``gymnasium.make("pursuit_env/Chaser-v0")`` (or
    ``Runner-v0``) with ``opponent=`` the other role: a planner level (chaser: naive, smart,
    smartest; runner: naive, smarter, smartest; small budgets ``-K -L --n-candidates`` by default so
    that training is not dominated by planning), ``scripted`` (the greedy agent), ``random``,
    or a saved model ``ppo:PATH.zip``.  ``--n-envs`` copies run in a ``DummyVecEnv`` or a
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
from pathlib import Path

from planners.experiments.cli import add_debug_flag, add_rrt_backend_flag, run_cli
from planners.experiments.training import ROLES, train
from pursuit_env.config import DEFAULT_MAX_CYCLES

OPPONENT_HELP = (
    "who plays the other role: a planner level (for a runner opponent: naive, smarter, smartest; for a "
    "chaser opponent: naive, smart, smartest; or an int level), scripted, random, or "
    "ppo:PATH.zip (default: naive)"
)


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
        choices=["auto", "dummy", "subproc", "batched"],
        default="auto",
        help="DummyVecEnv (one process), SubprocVecEnv, or batched: pursuit_v0.vector_env's "
        "worlds in one compiled step (pursuit_env.vector.make_sb3_vec_env; scripted/random "
        "opponents batched, planners called per world); auto: subproc when --n-envs > 1 and "
        "the opponent is a planner of level >= 1, else dummy",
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
    g.add_argument(
        "-T",
        type=int,
        default=DEFAULT_MAX_CYCLES,
        help="episode length max_cycles (default %(default)s, paper)",
    )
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
        "(planners.learned.BoxScaler, saved with the model); none: raw",
    )
    g.add_argument("--device", default="cpu", help="torch device (default cpu)")
    g.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch CPU threads (default 1: for these tiny nets more threads only "
        "contend with the envs)",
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
    g.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar on stderr (the line per evaluation stays)",
    )
    g.add_argument("--verbose", type=int, default=0, choices=[0, 1, 2], help="SB3 verbosity")
    add_rrt_backend_flag(p)
    add_debug_flag(p)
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
        value = getattr(args, name)
        if value < 1:
            flag = f"-{name}" if len(name) == 1 else f"--{name.replace('_', '-')}"
            p.error(f"{flag} must be an integer >= 1, got {value}")
    if args.eval_freq < 0:
        p.error(f"--eval-freq must be an integer >= 0, got {args.eval_freq}")
    if args.eval_episodes < 1:
        p.error(f"--eval-episodes must be an integer >= 1, got {args.eval_episodes}")
    if args.parameter_sharing and args.vec == "batched":
        p.error("--vec batched trains one role; it does not combine with --parameter-sharing")
    if args.final_eval_episodes is None:
        args.final_eval_episodes = args.eval_episodes
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    summary = train(args)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
