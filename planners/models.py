"""The nested generative models of the chaser-runner game (Algorithm 1 of the paper), at any
reasoning depth.

Every model here is a *sampler*: it draws ``n`` weighted samples and returns them with their
log weights, so that an outer model can nest it (nested importance sampling).  Nothing here
acts in an env, plots or writes files; the agents in :mod:`planners.agents` call these.

Time indexing.  An episode has positions ``x_0 .. x_T`` (``T = horizon`` steps).  A decision at
time ``t`` is made at ``x_t`` and chooses ``x_{t+1}``.  Full paths are arrays ``(..., T+1, 2)``.

The levels (``level`` is a parameter, the recursion does the rest):

* **chaser, level 0** (naive): goal ~ Uniform(landmarks), one RRT plan from the chaser's current
  position; log weight 0.
* **runner, level 0** (naive): start ~ Uniform(landmarks) (or the known start), goal ~ Uniform over
  the other landmarks, one RRT path over the whole episode; log weight 0.
* **runner, level j >= 1**: a level-0 runner path, one imagined level-(j-1) chaser from the
  chaser's current position; log weight ``-alpha * T_vis^R + log w~^C`` where ``T_vis^R`` counts the
  steps ``0..T`` at which the runner is visible to the chaser's *observed past* followed by the
  *imagined future*, and ``w~^C`` is the imagined chaser's own weight (1 for a naive chaser).
* **chaser, level m >= 1**: a level-0 chaser plan and ``L`` runner samples of level ``m-1``;
  log weight ``log mean_l exp(log w^R_l + alpha * T_vis^C_l)`` where ``T_vis^C_l`` counts the
  *future* steps ``t+1..T`` at which the runner sample is visible from the plan.  This is the
  paper's target density ``exp[alpha (T_vis^C - T_vis^R)]``: Algorithm 1's line
  ``w^{R,l} = exp(alpha T_vis)`` reads as overwriting the runner's weight, but the density and
  the paper's ``log Z^C`` formula use the product, which is what we implement.

Visibility inside the models follows the paper: "the direction of the chaser's line of sight
is determined by the imagined location of the runner" (``model_gaze="target"``: the imagined
chaser looks at the imagined runner, so the cone always contains it and visibility reduces to
range plus line of sight), with the range of the paper's code (0.4).  ``model_gaze="motion"``
looks along the imagined chaser's motion instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple, Protocol

import numpy as np

from planners.inference import log_mean_exp
from pursuit_env.city import City
from pursuit_env.core import DEFAULT_MAX_CYCLES
from pursuit_env.geometry import visible

__all__ = [
    "ModelConfig",
    "PathSamplerLike",
    "Situation",
    "PlanningModel",
    "ChaserSamples",
    "RunnerSamples",
    "motion_gaze",
    "LandmarkPathBank",
]


class PathSamplerLike(Protocol):
    """What the models need from a path sampler (``planners.rrt.PathSampler`` provides it)."""

    def sample_many(
        self, starts: np.ndarray, goals: np.ndarray, n_steps: int, rng: np.random.Generator
    ) -> np.ndarray: ...


@dataclass(frozen=True)
class ModelConfig:
    """Parameters shared by all levels of the nested models.

    Attributes
    ----------
    horizon:
        ``T``, the number of steps in an episode (the paper: 28; the env's ``max_cycles``).
    alpha:
        Utility scale in ``exp(+-alpha * T_visible)``.  The paper does not state it; 1.0 per
        visible time step is the natural reading and our default.
    fov_deg, view_range:
        The isovist used *inside* the models (the paper's code used a range of 0.4).
    model_gaze:
        ``"target"`` (the paper: an imagined chaser looks at the imagined runner) or
        ``"motion"`` (along the imagined chaser's motion).
    inner_L:
        Runner samples per imagined chaser of level >= 1 (only used at depth >= 3).
    condition_undetected:
        Opt-in: give weight 0 to runner samples that the chaser's observed past would already
        have seen (the paper assumes the episode only continues while undetected).
    distinct_runner_goal:
        Draw the runner's goal from the landmarks other than its start (True) or from all
        landmarks, the paper's literal ``Uniform(A..J)`` (False).
    """

    horizon: int = DEFAULT_MAX_CYCLES
    alpha: float = 1.0
    fov_deg: float = 45.0
    view_range: float = 0.4
    model_gaze: Literal["target", "motion"] = "target"
    inner_L: int = 4
    condition_undetected: bool = False
    distinct_runner_goal: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.horizon, int) and self.horizon >= 1):
            raise ValueError(f"horizon must be an int >= 1, got {self.horizon!r}")
        if not (math.isfinite(self.alpha) and self.alpha >= 0):
            raise ValueError(f"alpha must be finite and >= 0, got {self.alpha!r}")
        if not (0 < self.fov_deg <= 360):
            raise ValueError(f"fov_deg must be in (0, 360], got {self.fov_deg!r}")
        if not self.view_range > 0:
            raise ValueError(f"view_range must be > 0, got {self.view_range!r}")
        if self.model_gaze not in ("target", "motion"):
            raise ValueError(f"model_gaze must be 'target' or 'motion', got {self.model_gaze!r}")
        if not (isinstance(self.inner_L, int) and self.inner_L >= 1):
            raise ValueError(f"inner_L must be an int >= 1, got {self.inner_L!r}")


@dataclass(frozen=True)
class Situation:
    """What a reasoning agent knows at decision time ``t``.

    ``chaser_past`` holds the chaser's positions ``x^C_0 .. x^C_t`` (the chaser knows its own;
    the runner observes them).  ``runner_start`` is a known runner start (e.g. the paper's
    scenario) or ``None`` for Uniform(landmarks); ``runner_goal`` and ``chaser_goal`` likewise
    condition the models on known goals (the paper's Fig. 2 a-c), ``None`` = Uniform.
    """

    t: int
    chaser_past: np.ndarray
    runner_start: np.ndarray | None = None
    runner_goal: np.ndarray | None = None
    chaser_goal: np.ndarray | None = None

    def __post_init__(self) -> None:
        past = np.asarray(self.chaser_past, dtype=np.float64)
        if past.shape != (self.t + 1, 2):
            raise ValueError(f"chaser_past must have shape ({self.t + 1}, 2), got {past.shape}")
        object.__setattr__(self, "chaser_past", past)

    @property
    def chaser_position(self) -> np.ndarray:
        return self.chaser_past[-1]


class RunnerSamples(NamedTuple):
    paths: np.ndarray  # (n, T+1, 2) whole-episode runner paths
    log_weights: np.ndarray  # (n,)
    imagined_chasers: np.ndarray | None  # (n, T+1, 2) for level >= 1 (past + imagined future)


class ChaserSamples(NamedTuple):
    paths: np.ndarray  # (n, T+1, 2): observed past followed by the plan
    log_weights: np.ndarray  # (n,)
    runners: RunnerSamples | None  # paths (n, L, T+1, 2), log_weights (n, L) for level >= 1
    visible_steps: np.ndarray | None  # (n, L) T_vis^C per runner sample


def motion_gaze(paths: np.ndarray, initial: float = 0.0) -> np.ndarray:
    """Gaze along each path's motion, ``(..., H)`` radians; holds the last heading while
    standing still (``initial`` before the first move)."""
    d = np.diff(paths, axis=-2)
    moving = np.hypot(d[..., 0], d[..., 1]) > 1e-12
    ang = np.arctan2(d[..., 1], d[..., 0])
    out = np.empty(paths.shape[:-1])
    out[..., 0] = initial
    for i in range(ang.shape[-1]):
        out[..., i + 1] = np.where(moving[..., i], ang[..., i], out[..., i])
    out[..., 0] = np.where(moving[..., 0], ang[..., 0], initial)
    return out


class LandmarkPathBank:
    """An opt-in speed-up: ``M`` i.i.d. RRT paths of ``T+1`` positions for every ordered pair of
    distinct landmarks, drawn once; the level-0 runner model then draws its whole-episode paths
    (which depend on nothing but the two landmarks) uniformly from the bank instead of running
    the RRT each time.

    Each draw is still an exact RRT sample, but draws repeat, so the model's path distribution
    becomes the bank's empirical distribution (a Monte Carlo approximation that improves with
    ``M``).  Paths from other positions (chaser plans, imagined chasers, runners with a start
    that is not a landmark) are always sampled fresh.  The bank is a deterministic function of
    ``(city, sampler config, T, M, seed)``: every process that builds it gets the same arrays.
    """

    def __init__(self, paths: np.ndarray) -> None:
        if paths.ndim != 5 or paths.shape[0] != paths.shape[1] or paths.shape[-1] != 2:
            raise ValueError(
                f"bank must have shape (n_landmarks, n_landmarks, M, T+1, 2), got {paths.shape}"
            )
        self.paths = paths

    @classmethod
    def build(
        cls, city: City, sampler: PathSamplerLike, horizon: int, size: int, seed: int = 0
    ) -> LandmarkPathBank:
        n = len(city.landmark_names)
        xy = city.landmark_xy
        paths = np.zeros((n, n, size, horizon + 1, 2))
        for i in range(n):
            for j in range(n):
                if i == j:
                    paths[i, j] = xy[i]
                    continue
                rng = np.random.default_rng([seed, i, j, horizon, size])
                starts = np.broadcast_to(xy[i], (size, 2))
                goals = np.broadcast_to(xy[j], (size, 2))
                paths[i, j] = sampler.sample_many(starts, goals, horizon + 1, rng)
        return cls(paths)

    @classmethod
    def load(cls, path: str) -> LandmarkPathBank:
        with np.load(path) as z:
            return cls(z["paths"])

    def save(self, path: str) -> None:
        np.savez_compressed(path, paths=self.paths)

    def draw(
        self, start_idx: np.ndarray, goal_idx: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        pick = rng.integers(0, self.paths.shape[2], size=len(start_idx))
        return self.paths[start_idx, goal_idx, pick]


class PlanningModel:
    """The nested models over one city, with one path sampler and one config."""

    def __init__(
        self,
        city: City,
        sampler: PathSamplerLike,
        config: ModelConfig,
        bank: LandmarkPathBank | None = None,
    ) -> None:
        self.city = city
        self.sampler = sampler
        self.config = config
        if bank is not None and bank.paths.shape[-2] != config.horizon + 1:
            raise ValueError(
                f"path bank holds paths of {bank.paths.shape[-2]} positions, "
                f"the horizon needs {config.horizon + 1}"
            )
        self.bank = bank

    # -- primitives --------------------------------------------------------------------------
    def visible_counts(
        self, chaser_paths: np.ndarray, runner_paths: np.ndarray, first_step: int
    ) -> np.ndarray:
        """Number of steps ``tau >= first_step`` at which the runner is visible to the chaser.

        ``chaser_paths`` and ``runner_paths`` are ``(..., T+1, 2)`` and broadcast together.
        """
        cfg = self.config
        c = chaser_paths[..., first_step:, :]
        r = runner_paths[..., first_step:, :]
        c, r = np.broadcast_arrays(c, r)
        if cfg.model_gaze == "target":
            d = r - c
            gaze = np.arctan2(d[..., 1], d[..., 0])
        else:
            gaze = np.broadcast_to(motion_gaze(chaser_paths)[..., first_step:], c.shape[:-1])
        vis = visible(self.city, c, gaze, r, cfg.fov_deg, cfg.view_range)
        return vis.sum(axis=-1)

    def _uniform_landmarks(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.integers(0, len(self.city.landmark_names), size=n)

    def _plan(
        self, starts: np.ndarray, goals: np.ndarray, n_steps: int, rng: np.random.Generator
    ) -> np.ndarray:
        return self.sampler.sample_many(starts, goals, n_steps, rng)

    # -- level 0 -----------------------------------------------------------------------------
    def naive_chaser(self, sit: Situation, n: int, rng: np.random.Generator) -> ChaserSamples:
        """Level 0 chaser: goal ~ Uniform(landmarks), RRT plan from its current position."""
        T = self.config.horizon
        if sit.chaser_goal is None:
            goals = self.city.landmark_xy[self._uniform_landmarks(rng, n)]
        else:
            goals = np.broadcast_to(np.asarray(sit.chaser_goal, dtype=np.float64), (n, 2))
        starts = np.broadcast_to(sit.chaser_position, (n, 2))
        plans = self._plan(starts, goals, T - sit.t + 1, rng)
        past = np.broadcast_to(sit.chaser_past[:-1], (n, sit.t, 2))
        return ChaserSamples(np.concatenate([past, plans], axis=1), np.zeros(n), None, None)

    def naive_runner(self, sit: Situation, n: int, rng: np.random.Generator) -> RunnerSamples:
        """Level 0 runner: start, goal ~ Uniform(landmarks), one RRT path over the episode."""
        T = self.config.horizon
        n_lm = len(self.city.landmark_names)
        if sit.runner_start is None:
            start_idx = self._uniform_landmarks(rng, n)
            starts = self.city.landmark_xy[start_idx]
        else:
            starts = np.broadcast_to(np.asarray(sit.runner_start, dtype=np.float64), (n, 2))
            d = np.hypot(*(self.city.landmark_xy - starts[0]).T)
            start_idx = np.full(n, int(np.argmin(d)) if d.min() < 1e-9 else -1)
        goal_idx: np.ndarray | None
        if sit.runner_goal is not None:
            goal_idx = None
        elif self.config.distinct_runner_goal:
            # uniform over the landmarks other than the start
            goal_idx = rng.integers(0, n_lm - 1, size=n)
            goal_idx = np.where((start_idx >= 0) & (goal_idx >= start_idx), goal_idx + 1, goal_idx)
        else:
            goal_idx = self._uniform_landmarks(rng, n)
        if goal_idx is None:
            goals = np.broadcast_to(np.asarray(sit.runner_goal, dtype=np.float64), (n, 2))
        else:
            goals = self.city.landmark_xy[goal_idx]
        if self.bank is not None and goal_idx is not None and np.all(start_idx >= 0):
            paths = self.bank.draw(start_idx, goal_idx, rng)
        else:
            paths = self._plan(starts, goals, T + 1, rng)
        return RunnerSamples(paths, np.zeros(n), None)

    # -- any level ---------------------------------------------------------------------------
    def runner(self, sit: Situation, level: int, n: int, rng: np.random.Generator) -> RunnerSamples:
        """``n`` weighted runner samples of reasoning depth ``level``."""
        if level < 0:
            raise ValueError(f"level must be >= 0, got {level}")
        base = self.naive_runner(sit, n, rng)
        if level == 0:
            return base
        imagined = self.chaser(sit, level - 1, n, self.config.inner_L, rng)
        log_w = self.runner_log_weights(base.paths, imagined.paths) + imagined.log_weights
        return RunnerSamples(base.paths, log_w, imagined.paths)

    def runner_log_weights(self, runner_paths: np.ndarray, chaser_paths: np.ndarray) -> np.ndarray:
        """``-alpha * T_vis^R`` over the whole episode (chaser's past + imagined future)."""
        return -self.config.alpha * self.visible_counts(chaser_paths, runner_paths, 0)

    def chaser(
        self, sit: Situation, level: int, n: int, L: int, rng: np.random.Generator
    ) -> ChaserSamples:
        """``n`` weighted chaser plans of depth ``level``, each scored against ``L`` runners."""
        if level < 0:
            raise ValueError(f"level must be >= 0, got {level}")
        plans = self.naive_chaser(sit, n, rng)
        if level == 0:
            return plans
        runners = self.runner(sit, level - 1, n * L, rng)
        r_paths = runners.paths.reshape(n, L, *runners.paths.shape[1:])
        r_logw = runners.log_weights.reshape(n, L).copy()
        if self.config.condition_undetected:
            seen_before = self.visible_counts(sit.chaser_past, r_paths[..., : sit.t + 1, :], 0) > 0
            r_logw[seen_before] = -np.inf
        vis = self.visible_counts(plans.paths[:, None], r_paths, sit.t + 1)
        log_w = log_mean_exp(r_logw + self.config.alpha * vis, axis=1)
        imagined = None
        if runners.imagined_chasers is not None:
            imagined = runners.imagined_chasers.reshape(n, L, *runners.imagined_chasers.shape[1:])
        return ChaserSamples(
            plans.paths,
            np.asarray(log_w, dtype=np.float64),
            RunnerSamples(r_paths, r_logw, imagined),
            vis,
        )
