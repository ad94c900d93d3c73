"""The nested generative models of the chaser-runner game (Algorithm 1 of the paper), at any
reasoning depth.

Every model here is a *sampler* with the signature of the inference core
(:data:`planners.inference.Sampler`, ``(n, rng) -> (samples, log_weights)``): it draws ``n``
weighted samples, so that an outer model nests it by passing it to
:func:`planners.inference.importance_sample` (nested importance sampling).  Nothing here
acts in an env, plots or writes files; the agents in :mod:`planners.agents` call these.

Time indexing.  An episode has positions ``x_0 .. x_T`` (``T = horizon`` steps, the env's
``max_cycles``).  A decision at
time ``t`` is made at ``x_t`` and chooses ``x_{t+1}``.  Full paths are arrays ``(..., T+1, 2)``.

The levels (``level`` is a parameter, the recursion does the rest):

* **chaser, level 0** (naive): goal ~ Uniform(landmarks), one RRT plan from the chaser's current
  position; log weight 0.
* **runner, level 0** (naive): start ~ Uniform(landmarks) (or the known start), goal ~ Uniform over
  the other landmarks, one RRT path over the whole episode; log weight 0.
* **runner, level j >= 1**: a level-0 runner path and ``M`` imagined level-(j-1) chasers from
  the chaser's current position; log weight ``log mean_m exp(-alpha * T_vis^R_m + log w~^C_m)``
  where ``T_vis^R_m`` counts the steps ``0..T`` at which the runner is visible to the chaser's
  *observed past* followed by imagined future ``m``, and ``w~^C_m`` is that imagined chaser's own
  weight (1 for a naive chaser).  ``M = 1`` is the paper's Algorithm 1 (one imagined chaser).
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

from dataclasses import dataclass
from typing import Literal, NamedTuple, Protocol

import numpy as np

from planners.errors import AgentConfigError, check_bool, check_choice, check_int, check_real
from planners.inference import Sampler, importance_sample, log_mean_exp
from planners.streams import Rng
from pursuit_env.city import City
from pursuit_env.config import DEFAULT_FOV_DEG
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
    "RunnerEndpoints",
    "runner_endpoints",
    "uniform_landmarks",
]


class PathSamplerLike(Protocol):
    """What the models need from a path sampler (``planners.rrt.PathSampler`` provides it)."""

    def sample_many(
        self, starts: np.ndarray, goals: np.ndarray, n_steps: int, rng: Rng
    ) -> np.ndarray: ...


@dataclass(frozen=True)
class ModelConfig:
    """Parameters shared by all levels of the nested models.

    The game's own constants (the horizon ``T`` and the speed) are not here: they belong to
    the env (:class:`pursuit_env.config.EnvConfig`) and the agents take them from it.

    Attributes
    ----------
    alpha:
        Utility scale in ``exp(+-alpha * T_visible)``.  The paper does not state it; 1.0 per
        visible time step is the natural reading and our default.
    fov_deg, view_range:
        The isovist used *inside* the models (the paper's code used a range of 0.4;
        ``math.inf`` for unlimited).
    model_gaze:
        ``"target"`` (the paper: an imagined chaser looks at the imagined runner) or
        ``"motion"`` (along the imagined chaser's motion).
    inner_L:
        Runner samples per imagined chaser of level >= 1 (only used at depth >= 3).
    inner_M:
        Imagined chasers per runner sample of level >= 1 *inside the chaser's model*: each
        runner sample's weight is the log-mean-exp over ``inner_M`` imagined chasers (the
        acting runner's own budget is ``AgentConfig.M``).  Default 1: one imagined chaser, the
        paper's Algorithm 1.
    condition_undetected:
        Opt-in: give weight 0 to runner samples that the chaser's observed past would already
        have seen (the paper assumes the episode only continues while undetected).
    distinct_runner_goal:
        Draw the runner's goal from the landmarks other than its start (True) or from all
        landmarks, the paper's literal ``Uniform(A..J)`` (False).
    """

    alpha: float = 1.0
    fov_deg: float = DEFAULT_FOV_DEG
    view_range: float = 0.4
    model_gaze: Literal["target", "motion"] = "target"
    inner_L: int = 4
    inner_M: int = 1
    condition_undetected: bool = False
    distinct_runner_goal: bool = True

    def __post_init__(self) -> None:
        own = "ModelConfig"
        check_real(own, "alpha", self.alpha, low=0.0)
        check_real(own, "fov_deg", self.fov_deg, low=0.0, high=360.0, low_open=True)
        check_real(own, "view_range", self.view_range, low=0.0, low_open=True, finite=False)
        check_choice(own, "model_gaze", self.model_gaze, ("target", "motion"))
        check_int(own, "inner_L", self.inner_L)
        check_int(own, "inner_M", self.inner_M)
        check_bool(own, "condition_undetected", self.condition_undetected)
        check_bool(own, "distinct_runner_goal", self.distinct_runner_goal)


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
    """Weighted runner samples (one row per sample; a particle collection of the core)."""

    paths: np.ndarray  # (n, T+1, 2) whole-episode runner paths
    log_weights: np.ndarray  # (n,)
    imagined_chasers: np.ndarray | None = None  # (n, M, T+1, 2), level >= 1: past + future
    imagined_log_weights: np.ndarray | None = None  # (n, M): the imagined chasers' weights


class ChaserSamples(NamedTuple):
    """Weighted chaser plans (one row per plan; a particle collection of the core)."""

    paths: np.ndarray  # (n, T+1, 2): observed past followed by the plan
    log_weights: np.ndarray  # (n,)
    runners: RunnerSamples | None = None  # fields with leading (n, L) for level >= 1
    visible_steps: np.ndarray | None = None  # (n, L) T_vis^C per runner sample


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
    """An opt-in speed-up: ``size`` i.i.d. RRT paths of ``T+1`` positions for every ordered pair of
    distinct landmarks, drawn once; the level-0 runner model then draws its whole-episode paths
    (which depend on nothing but the two landmarks) uniformly from the bank instead of running
    the RRT each time.

    Each draw is still an exact RRT sample, but draws repeat, so the model's path distribution
    becomes the bank's empirical distribution (a Monte Carlo approximation that improves with
    ``size``).  Paths from other positions (chaser plans, imagined chasers, runners with a start
    that is not a landmark) are always sampled fresh.  The bank is a deterministic function of
    ``(city, sampler config, T, size, seed)``: every process that builds it gets the same arrays.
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

    def draw(self, start_idx: np.ndarray, goal_idx: np.ndarray, rng: Rng) -> np.ndarray:
        pick = rng.integers(0, self.paths.shape[2], size=len(start_idx))
        return self.paths[start_idx, goal_idx, pick]


def uniform_landmarks(city: City, n: int, rng: Rng) -> np.ndarray:
    """``n`` landmark indices of ``city``, i.i.d. uniform (one ``rng.integers`` draw)."""
    return rng.integers(0, len(city.landmark_names), size=n)


class RunnerEndpoints(NamedTuple):
    """Where ``n`` naive runners start and go: ``starts``, ``goals`` ``(n, 2)``; their landmark
    indices ``start_idx`` (-1 for a known start that is no landmark) and ``goal_idx`` (None
    for a known goal)."""

    starts: np.ndarray
    goals: np.ndarray
    start_idx: np.ndarray
    goal_idx: np.ndarray | None


def runner_endpoints(
    city: City, sit: Situation, n: int, rng: Rng, distinct_goal: bool
) -> RunnerEndpoints:
    """The level-0 runner's prior over its start and goal (the module docstring): the known
    ``sit.runner_start`` / ``sit.runner_goal`` where given, else Uniform(landmarks), the goal
    among the landmarks other than the start when ``distinct_goal``.  Draws the starts, then
    the goals, from ``rng``."""
    n_lm = len(city.landmark_names)
    if sit.runner_start is None:
        start_idx = uniform_landmarks(city, n, rng)
        starts = city.landmark_xy[start_idx]
    else:
        starts = np.broadcast_to(np.asarray(sit.runner_start, dtype=np.float64), (n, 2))
        d = np.hypot(*(city.landmark_xy - starts[0]).T)
        start_idx = np.full(n, int(np.argmin(d)) if d.min() < 1e-9 else -1)
    goal_idx: np.ndarray | None
    if sit.runner_goal is not None:
        goal_idx = None
    elif distinct_goal:
        # uniform over the landmarks other than the start
        goal_idx = rng.integers(0, n_lm - 1, size=n)
        goal_idx = np.where((start_idx >= 0) & (goal_idx >= start_idx), goal_idx + 1, goal_idx)
    else:
        goal_idx = uniform_landmarks(city, n, rng)
    if goal_idx is None:
        goals = np.broadcast_to(np.asarray(sit.runner_goal, dtype=np.float64), (n, 2))
    else:
        goals = city.landmark_xy[goal_idx]
    return RunnerEndpoints(starts, goals, start_idx, goal_idx)


class PlanningModel:
    """The nested models over one city, with one path sampler, one config and the game's
    horizon ``T`` (the env's ``max_cycles``).

    Each model is a sampler with the inference core's signature: :meth:`runner_sampler` and
    :meth:`chaser_sampler` return ``(n, rng) -> (samples, log_weights)`` callables, and the
    levels nest by passing them to :func:`planners.inference.importance_sample` (a level-k
    model draws its level-(k-1) samples through the other role's sampler).  :meth:`runner`
    and :meth:`chaser` are the same samplers called directly.
    """

    def __init__(
        self,
        city: City,
        sampler: PathSamplerLike,
        config: ModelConfig,
        horizon: int,
        bank: LandmarkPathBank | None = None,
    ) -> None:
        self.city = city
        self.sampler = sampler
        self.config = config
        self.horizon = check_int("PlanningModel", "horizon", horizon)
        if bank is not None and bank.paths.shape[-2] != horizon + 1:
            raise AgentConfigError(
                f"path bank holds paths of {bank.paths.shape[-2]} positions, "
                f"the horizon needs {horizon + 1}"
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

    def _plan(self, starts: np.ndarray, goals: np.ndarray, n_steps: int, rng: Rng) -> np.ndarray:
        return self.sampler.sample_many(starts, goals, n_steps, rng)

    # -- the samplers ------------------------------------------------------------------------
    def runner_sampler(self, sit: Situation, level: int, M: int | None = None) -> Sampler:
        """The level-``level`` runner model as a sampler ``(n, rng) -> (RunnerSamples, log_w)``
        (``M`` imagined chasers per sample, default ``config.inner_M``)."""

        def sample(n: int, rng: Rng) -> tuple[RunnerSamples, np.ndarray]:
            out = self.runner(sit, level, n, rng, M=M)
            return out, out.log_weights

        return sample

    def chaser_sampler(self, sit: Situation, level: int, L: int) -> Sampler:
        """The level-``level`` chaser model as a sampler ``(n, rng) -> (ChaserSamples, log_w)``
        (``L`` runner samples per plan)."""

        def sample(n: int, rng: Rng) -> tuple[ChaserSamples, np.ndarray]:
            out = self.chaser(sit, level, n, L, rng)
            return out, out.log_weights

        return sample

    # -- level 0 -----------------------------------------------------------------------------
    def naive_chaser(self, sit: Situation, n: int, rng: Rng) -> ChaserSamples:
        """Level 0 chaser: goal ~ Uniform(landmarks), RRT plan from its current position."""
        T = self.horizon
        if sit.chaser_goal is None:
            goals = self.city.landmark_xy[uniform_landmarks(self.city, n, rng)]
        else:
            goals = np.broadcast_to(np.asarray(sit.chaser_goal, dtype=np.float64), (n, 2))
        starts = np.broadcast_to(sit.chaser_position, (n, 2))
        plans = self._plan(starts, goals, T - sit.t + 1, rng)
        past = np.broadcast_to(sit.chaser_past[:-1], (n, sit.t, 2))
        return ChaserSamples(np.concatenate([past, plans], axis=1), np.zeros(n))

    def naive_runner(self, sit: Situation, n: int, rng: Rng) -> RunnerSamples:
        """Level 0 runner: start, goal ~ Uniform(landmarks), one RRT path over the episode."""
        T = self.horizon
        ends = runner_endpoints(self.city, sit, n, rng, self.config.distinct_runner_goal)
        if self.bank is not None and ends.goal_idx is not None and np.all(ends.start_idx >= 0):
            paths = self.bank.draw(ends.start_idx, ends.goal_idx, rng)
        else:
            paths = self._plan(ends.starts, ends.goals, T + 1, rng)
        return RunnerSamples(paths, np.zeros(n))

    # -- any level ---------------------------------------------------------------------------
    def runner(
        self,
        sit: Situation,
        level: int,
        n: int,
        rng: Rng,
        M: int | None = None,
    ) -> RunnerSamples:
        """``n`` weighted runner samples of reasoning depth ``level``; a level >= 1 sample is
        weighed by :meth:`runner_risk` over ``M`` imagined chasers (default
        ``config.inner_M``)."""
        if level < 0:
            raise ValueError(f"level must be >= 0, got {level}")
        base = self.naive_runner(sit, n, rng)
        if level == 0:
            return base
        m = self.config.inner_M if M is None else check_int("runner", "M", M)
        return self.runner_risk(sit, base.paths, level - 1, m, rng)

    def runner_risk(
        self,
        sit: Situation,
        runner_paths: np.ndarray,
        chaser_level: int,
        M: int,
        rng: Rng,
    ) -> RunnerSamples:
        """Weigh whole-episode runner paths ``(n, T+1, 2)`` by their risk: draw ``n * M``
        imagined level-``chaser_level`` chasers (through :meth:`chaser_sampler`, ``inner_L``
        runner samples each) and give path ``i`` the weight :meth:`risk_log_weights` over its
        ``M`` chasers.  The acting runner and the chaser's model of it both use this."""
        n = len(runner_paths)
        inner = importance_sample(
            self.chaser_sampler(sit, chaser_level, self.config.inner_L), n * M, rng
        )
        c_paths = inner.samples.paths.reshape(n, M, *inner.samples.paths.shape[1:])
        c_logw = inner.log_weights.reshape(n, M)
        log_w = self.risk_log_weights(runner_paths, c_paths, c_logw)
        return RunnerSamples(runner_paths, log_w, c_paths, c_logw)

    def risk_log_weights(
        self, runner_paths: np.ndarray, chaser_paths: np.ndarray, chaser_log_weights: np.ndarray
    ) -> np.ndarray:
        """The runner's risk estimator: ``log mean_m exp(-alpha T_vis^R(x, c_m) + log w~_m)``.

        ``runner_paths`` ``(n, T+1, 2)``; ``chaser_paths`` ``(n, M, T+1, 2)`` imagined chasers
        (observed past + imagined future) with their own log weights ``(n, M)`` (0 for naive
        chasers).  ``exp`` of the result is an unbiased estimate of ``E_c[exp(-alpha T_vis)]``
        under the imagined chaser's (weighted) distribution: a log-mean-exp, never a mean of
        the log weights.  With ``M = 1`` it is ``-alpha T_vis^R + log w~``, bit for bit.
        """
        per_chaser = self.runner_log_weights(runner_paths[:, None], chaser_paths)
        return np.asarray(log_mean_exp(per_chaser + chaser_log_weights, axis=1), dtype=np.float64)

    def runner_log_weights(self, runner_paths: np.ndarray, chaser_paths: np.ndarray) -> np.ndarray:
        """``-alpha * T_vis^R`` over the whole episode (chaser's past + imagined future)."""
        return -self.config.alpha * self.visible_counts(chaser_paths, runner_paths, 0)

    def chaser(self, sit: Situation, level: int, n: int, L: int, rng: Rng) -> ChaserSamples:
        """``n`` weighted chaser plans of depth ``level``, each scored against ``L`` runners
        drawn through :meth:`runner_sampler` (level ``level - 1``)."""
        if level < 0:
            raise ValueError(f"level must be >= 0, got {level}")
        plans = self.naive_chaser(sit, n, rng)
        if level == 0:
            return plans
        inner = importance_sample(self.runner_sampler(sit, level - 1), n * L, rng)
        runners = type(inner.samples)(
            *(None if f is None else f.reshape(n, L, *f.shape[1:]) for f in inner.samples)
        )
        r_logw = runners.log_weights.copy()
        if self.config.condition_undetected:
            past = runners.paths[..., : sit.t + 1, :]
            seen_before = self.visible_counts(sit.chaser_past, past, 0) > 0
            r_logw[seen_before] = -np.inf
        vis = self.visible_counts(plans.paths[:, None], runners.paths, sit.t + 1)
        log_w = log_mean_exp(r_logw + self.config.alpha * vis, axis=1)
        return ChaserSamples(
            plans.paths,
            np.asarray(log_w, dtype=np.float64),
            runners._replace(log_weights=r_logw),
            vis,
        )
