"""Behaviour cloning from a Minari dataset of planner episodes, and its paired evaluation.

A small MLP maps the Gym observation (14 floats, scaled to ``[-1, 1]`` by the observation
box) to the action (3 floats in ``[-1, 1]``, a ``tanh`` output), trained with the mean squared
error on the recorded continuous actions (torch, the ``rl`` extra).  The trained weights are
kept as plain numpy arrays (:class:`BCPolicy`, an ``.npz`` file): acting needs no torch, and
the policy plays through the same episode loop as the planners
(:mod:`planners.experiments.datasets`, spec ``bc:PATH``).

Randomness: the weights' initialisation, the held-out episode split and the minibatch order
come from one ``numpy.random.Generator`` seeded by ``seed`` (no global torch or numpy RNG);
training runs on the CPU in float32, so the same seed on the same machine gives the same
weights.  A known limit of the plain MSE: the gaze action is an angle / pi, so it wraps at
+-1 and the regression averages across the cut.

:func:`evaluate_policies` plays every policy on the same fresh seeds (paired: the same starts,
goals and opponent draws, see :func:`~planners.experiments.datasets.episode_seeds`) and
reports detection rates with 95% Wilson intervals and exact McNemar tests between policies.
``scripts/bc_example.py`` runs the whole example (record, train, evaluate).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import MissingExtraError
from planners.experiments.bc_policy import BCPolicy
from planners.experiments.datasets import DatasetConfig, load_episode, record_dataset
from planners.experiments.options import PlannerOptions
from planners.experiments.stats import mcnemar_exact, wilson_interval

__all__ = [
    "BCExampleConfig",
    "BCPolicy",
    "BCTrainConfig",
    "MissingTorchError",
    "dataset_arrays",
    "evaluate_policies",
    "result_markdown",
    "run_bc_example",
    "train_bc",
]


class MissingTorchError(MissingExtraError):
    """Training needs torch (the optional extra ``rl``)."""


@dataclass(frozen=True)
class BCTrainConfig:
    """Options of :func:`train_bc`."""

    hidden: tuple[int, ...] = (64, 64)
    epochs: int = 200
    batch_size: int = 256
    lr: float = 1e-3
    holdout: float = 0.1  # share of the episodes kept out of training (validation loss)
    seed: int = 0
    threads: int = 1  # torch's intra-op threads while training (restored after)

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(self.hidden))
        for name in ("epochs", "batch_size", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise ValueError(f"hidden sizes must be integers >= 1, got {self.hidden!r}")
        if not (isinstance(self.lr, (int, float)) and math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"lr must be a finite number > 0, got {self.lr!r}")
        if not 0.0 <= self.holdout < 1.0:
            raise ValueError(f"holdout must be in [0, 1), got {self.holdout!r}")


def dataset_arrays(dataset: Any) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per episode of a Minari dataset: the observations the actions were taken on
    (``(T, 14)``, the last observation dropped) and the actions (``(T, 3)``)."""
    obs, act = [], []
    for ep in dataset.iterate_episodes():
        obs.append(np.asarray(ep.observations[:-1], dtype=np.float32))
        act.append(np.asarray(ep.actions, dtype=np.float32))
    return obs, act


def train_bc(
    observations: Sequence[np.ndarray],
    actions: Sequence[np.ndarray],
    low: np.ndarray,
    high: np.ndarray,
    config: BCTrainConfig | None = None,
) -> tuple[BCPolicy, dict[str, Any]]:
    """Fit a :class:`BCPolicy` to per-episode ``(observations, actions)`` with the MSE; returns
    the policy and a report (sizes, per-epoch train loss, final held-out loss, seconds)."""
    try:
        import torch
    except ImportError as exc:
        raise MissingTorchError(
            f"behaviour cloning needs torch: pip install 'pursuit[rl]' ({exc})"
        ) from exc
    cfg = config or BCTrainConfig()
    if len(observations) != len(actions) or not observations:
        raise ValueError("give the observations and actions of at least one episode")
    rng = np.random.default_rng(cfg.seed)
    n_ep = len(observations)
    order = rng.permutation(n_ep)
    n_hold = int(round(cfg.holdout * n_ep)) if n_ep > 1 else 0
    hold, train = sorted(order[:n_hold].tolist()), sorted(order[n_hold:].tolist())
    shell = BCPolicy([np.zeros((1, 1))], [np.zeros(1)], low, high)  # only for scaling

    def stack(idx: list[int]) -> tuple[Any, Any]:
        if not idx:
            return None, None
        x = shell.scale(np.concatenate([observations[i] for i in idx]))
        y = np.concatenate([actions[i] for i in idx]).astype(np.float32)
        return torch.from_numpy(x), torch.from_numpy(y)

    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)  # a tiny MLP: more threads only contend on a busy machine
    try:
        return _fit(torch, cfg, rng, stack, train, hold, low, high)
    finally:
        torch.set_num_threads(threads)


def _fit(
    torch: Any,
    cfg: BCTrainConfig,
    rng: np.random.Generator,
    stack: Any,
    train: list[int],
    hold: list[int],
    low: np.ndarray,
    high: np.ndarray,
) -> tuple[BCPolicy, dict[str, Any]]:
    x_train, y_train = stack(train)
    x_hold, y_hold = stack(hold)
    sizes = [x_train.shape[1], *cfg.hidden, y_train.shape[1]]
    layers: list[Any] = []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        lin = torch.nn.Linear(fan_in, fan_out)
        bound = 1.0 / math.sqrt(fan_in)  # torch's default range, drawn from our generator
        with torch.no_grad():
            lin.weight.copy_(
                torch.from_numpy(rng.uniform(-bound, bound, (fan_out, fan_in)).astype(np.float32))
            )
            lin.bias.copy_(torch.from_numpy(rng.uniform(-bound, bound, fan_out).astype(np.float32)))
        layers += [lin, torch.nn.Tanh()]
    model = torch.nn.Sequential(*layers)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    loss_fn = torch.nn.MSELoss()
    n = x_train.shape[0]
    losses = []
    t0 = time.perf_counter()
    for _ in range(cfg.epochs):
        perm = torch.from_numpy(rng.permutation(n))
        total = 0.0
        for s in range(0, n, cfg.batch_size):
            idx = perm[s : s + cfg.batch_size]
            opt.zero_grad()
            loss = loss_fn(model(x_train[idx]), y_train[idx])
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / n)
    seconds = time.perf_counter() - t0
    with torch.no_grad():
        hold_loss = float(loss_fn(model(x_hold), y_hold)) if x_hold is not None else None
        lins = [m for m in model if isinstance(m, torch.nn.Linear)]
        policy = BCPolicy(
            [m.weight.numpy().copy() for m in lins],
            [m.bias.numpy().copy() for m in lins],
            low,
            high,
        )
    # the mean-action baseline: what the MSE would be by predicting the training mean
    mean_loss = float(((y_train - y_train.mean(0)) ** 2).mean())
    report = {
        "config": dataclasses.asdict(cfg),
        "train_episodes": len(train),
        "holdout_episodes": len(hold),
        "train_transitions": int(n),
        "holdout_transitions": 0 if x_hold is None else int(x_hold.shape[0]),
        "train_loss_first_epoch": losses[0],
        "train_loss": losses[-1],
        "holdout_loss": hold_loss,
        "train_mean_action_mse": mean_loss,
        "train_seconds": seconds,
    }
    return policy, report


def evaluate_policies(
    policies: dict[str, str],
    out: Path,
    base: DatasetConfig,
) -> dict[str, Any]:
    """Play every policy of ``{name: spec}`` (a planner level, ``random``, ``bc:PATH``) for
    ``base.episodes`` episodes on the seeds of ``base.seed`` (paired across policies; resumable
    episode folders ``out/<name>``, no dataset); returns rates with Wilson intervals, the mean
    length of the actions' velocity part (``mean_move``, 1 = full speed) and McNemar tests of
    every pair."""
    results: dict[str, Any] = {}
    outcomes: dict[str, list[bool]] = {}
    for name, spec in policies.items():
        args = dataclasses.replace(
            base, out=out / name, level=spec, dataset=False, dataset_id="pursuit/eval-v0"
        )
        t0 = time.perf_counter()
        summary = record_dataset(args)
        files = sorted((out / name / "episodes").glob("episode-*.npz"))[: base.episodes]
        eps = [load_episode(f) for f in files]
        outcomes[name] = [bool(ep["terminations"][-1]) for ep in eps]
        moves = np.concatenate([ep["actions"][:, :2] for ep in eps])
        x, n = sum(outcomes[name]), len(eps)
        results[name] = {
            "spec": spec,
            "detected": x,
            "n": n,
            "rate": x / n,
            "wilson95": list(wilson_interval(x, n)),
            "mean_steps": summary["mean_steps"],
            "mean_move": float(np.hypot(moves[:, 0], moves[:, 1]).mean()),
            "runtime_s_per_episode": summary["runtime_s_per_episode"],
            "runtime_s_median": summary["runtime_s_median"],
            "wall_s_this_run": time.perf_counter() - t0,
            "episodes_run_now": summary["ran"],
        }
    tests = [
        {"a": a, "b": b, "pairs": len(outcomes[a]), **mcnemar_exact(outcomes[a], outcomes[b])}
        for a, b in combinations(policies, 2)
    ]
    return {"rates": results, "mcnemar": tests}


# -- the example, end to end ----------------------------------------------------------------------
@dataclass(frozen=True)
class BCExampleConfig:
    """Arguments of ``scripts/bc_example.py``: record ``episodes`` of the smart chaser (its
    options ``planner``: :class:`~planners.experiments.options.PlannerOptions`) against the
    naive runner (seed ``seed``), clone it, then evaluate the clone, the random chaser and the
    smart planner on ``eval_episodes`` fresh paired seeds (``eval_seed``)."""

    out: Path
    episodes: int = 150
    eval_episodes: int = 100
    planner: PlannerOptions = dataclasses.field(default_factory=PlannerOptions)
    T: int = 28
    seed: int = 0
    eval_seed: int = 1
    workers: int = 1
    train: BCTrainConfig = dataclasses.field(default_factory=BCTrainConfig)
    dataset_id: str = "pursuit/smart-chaser-v0"

    def __post_init__(self) -> None:
        from planners.experiments.datasets import DatasetConfigError

        object.__setattr__(self, "out", Path(self.out))
        if self.eval_seed == self.seed:
            raise DatasetConfigError(
                f"eval_seed must differ from seed (the evaluation is on fresh seeds), both {self.seed}"
            )
        v = self.eval_episodes
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise DatasetConfigError(f"eval_episodes must be an integer >= 1, got {v!r}")

    def recording(self, **kw: Any) -> DatasetConfig:
        base: dict[str, Any] = dict(
            out=self.out / "train",
            role="chaser",
            level="smart",
            opponent="naive",
            planner=self.planner,
            T=self.T,
            episodes=self.episodes,
            seed=self.seed,
            workers=self.workers,
            dataset_id=self.dataset_id,
        )
        return DatasetConfig(**(base | kw))


def run_bc_example(cfg: BCExampleConfig) -> dict[str, Any]:
    """Record (resumable), train, evaluate; writes ``OUT/bc_policy.npz``, ``OUT/result.json``
    and ``OUT/result.md`` and returns the result."""
    from planners.experiments.datasets import load_dataset
    from planners.experiments.storage import atomic_write_json, atomic_write_text, project_commit

    rec_args = cfg.recording()
    eval_args = cfg.recording(
        out=cfg.out / "eval", episodes=cfg.eval_episodes, seed=cfg.eval_seed, dataset=False
    )
    # arguments checked before anything runs (the BC file does not exist yet)
    from planners.experiments.datasets import validate

    validate(eval_args).close()
    t0 = time.perf_counter()
    rec = record_dataset(rec_args)
    record_wall = time.perf_counter() - t0
    ds = load_dataset(rec_args.out, cfg.dataset_id)
    obs, act = dataset_arrays(ds)
    space = ds.observation_space
    policy, report = train_bc(obs, act, space.low, space.high, cfg.train)
    policy_file = cfg.out / "bc_policy.npz"
    policy.save(policy_file)
    # the clone's evaluation folder is named by its weights: a retrained clone is evaluated
    # afresh, the same one (same data, options and seed) resumes
    bc_name = f"bc-{policy.digest()[:12]}"
    t1 = time.perf_counter()
    evaluation = evaluate_policies(
        {bc_name: f"bc:{policy_file}", "random": "random", "smart": "smart"},
        cfg.out / "eval",
        eval_args,
    )
    rates = evaluation["rates"]
    evaluation["rates"] = {"bc": rates[bc_name], "random": rates["random"], "smart": rates["smart"]}
    for t in evaluation["mcnemar"]:
        t["a"], t["b"] = ("bc" if x == bc_name else x for x in (t["a"], t["b"]))
    evaluation["bc_digest"] = policy.digest()
    eval_wall = time.perf_counter() - t1
    result = {
        "what": (
            "behaviour cloning of the smart chaser (planner K, L) from a Minari dataset of its "
            "episodes against the naive runner (pursuit_env/Chaser-v0); detection rates against "
            "the naive runner on fresh paired seeds: the BC policy, the random chaser and the "
            "smart planner itself"
        ),
        "config": {
            **{k: v for k, v in dataclasses.asdict(cfg).items() if k != "train"},
            "out": str(cfg.out),
        },
        "dataset": {
            "dataset_id": cfg.dataset_id,
            "episodes": rec["episodes"],
            "transitions": rec["steps"],
            "smart_detection_rate_train_seeds": rec["detection_rate"],
            "wilson95": rec["wilson95"],
            "runtime_s_per_episode": rec["runtime_s_per_episode"],
            "runtime_s_median": rec["runtime_s_median"],
            "runtime_s_total": rec["runtime_s_total"],
            "wall_s_this_run": record_wall,
            "episodes_run_now": rec["ran"],
        },
        "training": report,
        "evaluation": evaluation,
        "eval_wall_s_this_run": eval_wall,
        "ppo": None,
        "commit": project_commit(),
    }
    atomic_write_json(cfg.out / "result.json", result)
    atomic_write_text(cfg.out / "result.md", result_markdown(result))
    return result


def result_markdown(result: dict[str, Any]) -> str:
    """The evaluation table (and the McNemar tests) of :func:`run_bc_example`'s result."""
    ev = result["evaluation"]
    n = next(iter(ev["rates"].values()))["n"]
    lines = [
        f"Chaser vs the naive runner, {n} fresh paired seeds (T={result['config']['T']}):\n",
        "| chaser | detected | rate | 95% Wilson | mean steps | mean move | s / episode (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in ev["rates"].items():
        lo, hi = r["wilson95"]
        lines.append(
            f"| {name} | {r['detected']}/{r['n']} | {r['rate']:.2f} | [{lo:.2f}, {hi:.2f}] | "
            f"{r['mean_steps']:.1f} | {r['mean_move']:.2f} | {r['runtime_s_median']:.2f} |"
        )
    lines += ["", "| McNemar: A | B | pairs | only A | only B | p |", "|---|---|---|---|---|---|"]
    for t in ev["mcnemar"]:
        lines.append(
            f"| {t['a']} | {t['b']} | {t['pairs']} | {t['a_only']} | {t['b_only']} | "
            f"{t['p_value']:.3g} |"
        )
    d, tr = result["dataset"], result["training"]
    hold = "n/a" if tr["holdout_loss"] is None else f"{tr['holdout_loss']:.4f}"
    lines += [
        "",
        f"Training data: {d['episodes']} episodes, {d['transitions']} transitions "
        f"(median {d['runtime_s_median']:.1f} s per episode); BC MSE train "
        f"{tr['train_loss']:.4f}, held-out {hold} (predicting the mean action: "
        f"{tr['train_mean_action_mse']:.4f}).  Mean move: the mean length of the action's "
        "velocity part (1 = full speed).",
    ]
    return "\n".join(lines) + "\n"
