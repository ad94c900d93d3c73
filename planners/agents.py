"""Planning-as-inference agents that play ``pursuit_v0`` through its API: observation in,
action out.

``make_agent(role, level)`` builds every agent of the paper from one recursive model
(:mod:`planners.models`):

=========  =====  ===========  ==========================================================
role       level  paper name   decision
=========  =====  ===========  ==========================================================
chaser     0      naive        goal ~ Uniform(landmarks), follow one RRT path, new goal on
                               arrival; gaze along motion
chaser     k>=1   smart (1),   one SMC step of the inference core over its own moves: ``K``
                  smartest (2) plans from its true position, each weighted by ``L``
                               level-(k-1) runner samples; the move is the next position of
                               the first resampled plan; gaze at the belief (weighted runner
                               samples)
runner     0      naive        one RRT path from its position to its goal, followed
runner     k>=1   smarter (1)  ``n_candidates`` RRT paths to its goal, each weighted by its
                               risk: the log-mean-exp of ``exp(-alpha T_vis) w~`` over ``M``
                               imagined level-(k-1) chasers from the chaser's last observed
                               position; follows one drawn by weight (an SMC step with n = 1)
=========  =====  ===========  ==========================================================

An agent keeps its clock and its beliefs from the observations it is given: ``act`` called
twice on the same observation returns the same action without drawing again.  Every random
draw comes from the agent's own ``numpy.random.Generator`` (seeded by ``reset(seed=...)``);
with ``workers > 1`` the chaser's particles are evaluated in a process pool in a fixed number
of chunks with deterministically spawned child seeds, so the episode is the same, bit for
bit, for any number of workers.

Each level >= 1 decision is kept as a typed :class:`Decision` (``agent.decision``: the core's
:class:`~planners.inference.SMCStep`, log Z and ESS per level); ``agent.diagnostics`` and
:meth:`PlannerAgent.overlays` are built from it.

Re-planning.  The acting runner plans once by default (``replan_every=None``), as the paper's
code does and as the chaser's model of it assumes (a level-(k-1) runner sample is one
whole-episode path): a re-planning runner is a different agent from the one the chaser reasons
about.  ``replan_every=n`` re-plans every ``n`` steps, each time over ``M`` fresh imagined
chasers from the chaser's observed past; whether that pays is for the science run to choose.

Configs compose: :class:`AgentConfig` holds the env's config (horizon and speed, never copied),
a :class:`~planners.models.ModelConfig` and an RRT config; :func:`make_agent` maps the flat
keyword options (:data:`AGENT_OPTIONS`) onto it.  Bad input raises the typed errors of
:mod:`planners.errors`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import hashlib
import math
import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, fields
from typing import Any, Literal, NamedTuple, cast

import numpy as np

from planners.errors import (
    AgentConfigError,
    EnvMismatchError,
    ObservationError,
    UnknownOptionError,
    check_choice,
    check_int,
)
from planners.inference import SMCStep, ess, log_mean_exp, normalized_weights, smc_step
from planners.models import (
    ChaserSamples,
    LandmarkPathBank,
    ModelConfig,
    PlanningModel,
    RunnerSamples,
    Situation,
)
from planners.rrt import PathSampler, RRTConfig, share_threads
from pursuit_env.city import City, load_city
from pursuit_env.config import DEFAULT_SPEED, EnvConfig
from pursuit_env.errors import ConfigError
from pursuit_env.geometry import visible
from pursuit_env.state import (
    OBS_DIM,
    OBS_GAZE_COS,
    OBS_GAZE_SIN,
    OBS_GOAL_X,
    OBS_GOAL_Y,
    OBS_OTHER_SEEN,
    OBS_OTHER_X,
    OBS_OTHER_Y,
    OBS_ROLE,
    OBS_T,
    OBS_X,
    OBS_Y,
)

__all__ = [
    "AGENT_OPTIONS",
    "AgentConfig",
    "Decision",
    "PlannerAgent",
    "agent_config",
    "agent_options",
    "make_agent",
    "make_path_sampler",
    "LEVEL_NAMES",
    "parse_level",
]

Role = Literal["chaser", "runner"]

LEVEL_NAMES: dict[str, dict[str, int]] = {
    "chaser": {"naive": 0, "smart": 1, "smartest": 2},
    "runner": {"naive": 0, "smarter": 1, "smartest": 2},
}


def parse_level(role: str, level: int | str) -> int:
    """A level as an int: ``0, 1, 2, ...`` or a name (``naive``, ``smart``, ``smartest``,
    ``smarter``)."""
    if role not in LEVEL_NAMES:
        raise AgentConfigError(f"role must be 'chaser' or 'runner', got {role!r}")
    if isinstance(level, (int, np.integer)) and not isinstance(level, bool):
        if level < 0:
            raise AgentConfigError(f"level must be >= 0, got {level}")
        return int(level)
    if isinstance(level, str):
        if level.isdigit():
            return int(level)
        try:
            return LEVEL_NAMES[role][level]
        except KeyError:
            raise AgentConfigError(
                f"unknown {role} level {level!r}; use an int >= 0 or one of "
                f"{', '.join(LEVEL_NAMES[role])}"
            ) from None
    raise AgentConfigError(
        f"level must be an int >= 0 or a name, got {type(level).__name__} {level!r}"
    )


_OWN = "AgentConfig"


@dataclass(frozen=True, eq=False)
class AgentConfig:
    """Options of a planner agent, composed of the configs of its parts.

    ``env`` is the game the agent plays (its horizon ``T = env.max_cycles`` and its speed
    ``env.speed`` come from there, never copied); ``model`` the nested models' parameters
    (:class:`~planners.models.ModelConfig`); ``rrt`` the path sampler's
    (:class:`~planners.rrt.RRTConfig`, ``None`` for its defaults; its ``speed`` is always
    replaced by the env's).  The remaining fields are the agent's own budget and behaviour;
    :data:`AGENT_OPTIONS` documents every option :func:`make_agent` accepts.
    """

    env: EnvConfig = field(default_factory=EnvConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    rrt: RRTConfig | None = None
    rrt_backend: Literal["compiled", "ompl"] = "compiled"
    K: int = 128
    L: int = 16
    M: int = 1
    n_candidates: int = 64
    runner_start: str | None = None
    gaze: Literal["belief", "motion"] = "belief"
    replan_every: int | None = None
    workers: int = 1
    n_chunks: int = 8
    runner_path_bank: int | str | None = None
    bank_seed: int = 0

    def __post_init__(self) -> None:
        for name, kind in (("env", EnvConfig), ("model", ModelConfig)):
            if not isinstance(getattr(self, name), kind):
                raise AgentConfigError(
                    f"{_OWN}.{name} must be a {kind.__name__}, got {getattr(self, name)!r}"
                )
        if self.rrt is not None and not isinstance(self.rrt, RRTConfig):
            raise AgentConfigError(f"{_OWN}.rrt must be None or an RRTConfig, got {self.rrt!r}")
        for name in ("K", "L", "M", "n_candidates", "workers", "n_chunks"):
            check_int(_OWN, name, getattr(self, name))
        check_int(_OWN, "bank_seed", self.bank_seed, low=0)
        check_choice(_OWN, "gaze", self.gaze, ("belief", "motion"))
        check_choice(_OWN, "rrt_backend", self.rrt_backend, ("compiled", "ompl"))
        if self.replan_every is not None:
            check_int(_OWN, "replan_every", self.replan_every)
        if self.runner_start is not None and not isinstance(self.runner_start, str):
            raise AgentConfigError(
                f"{_OWN}.runner_start must be None or a landmark name, got {self.runner_start!r}"
            )
        bank = self.runner_path_bank
        if bank is not None and not isinstance(bank, str):
            check_int(_OWN, "runner_path_bank", bank)

    @property
    def max_cycles(self) -> int:
        """The horizon ``T``: the env's ``max_cycles``."""
        return self.env.max_cycles

    @property
    def speed(self) -> float:
        """The env's distance per step."""
        return self.env.speed

    def rrt_config(self) -> RRTConfig:
        """The path sampler's config, moving at the env's speed."""
        return dataclasses.replace(self.rrt or RRTConfig(), speed=self.env.speed)


def make_path_sampler(city: City, config: AgentConfig) -> PathSampler:
    """The one place where the agents build a path sampler (in the agent, in each worker
    process and for path banks)."""
    return PathSampler(city, config.rrt_config(), backend=config.rrt_backend)


# -- landmark path banks, built once per process ------------------------------------------------
_BANKS: dict[tuple[Any, ...], LandmarkPathBank] = {}


def _geometry_key(city: City) -> str:
    """A digest of what a landmark path bank depends on in ``city``: its bounds, building edges
    (and where each building's edges start) and landmark positions, not its name."""
    h = hashlib.sha256(repr(tuple(float(b) for b in city.bounds)).encode())
    for arr in (city.edges, city.building_edge_start, city.landmark_xy):
        a = np.ascontiguousarray(arr)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def get_path_bank(city: City, config: AgentConfig, sampler: PathSampler) -> LandmarkPathBank | None:
    """The runner path bank the config asks for (cached per process), or ``None``.

    A built bank is cached under the city's geometry (:func:`_geometry_key`), the sampler's
    config and backend, ``T``, the bank's size and seed, so cities that share a name but not
    their buildings or landmarks get banks of their own; a bank file is cached under its path.
    """
    spec = config.runner_path_bank
    if spec is None:
        return None
    key: tuple[Any, ...]
    if isinstance(spec, str):
        key = ("file", os.path.abspath(spec))
        if key not in _BANKS:
            _BANKS[key] = LandmarkPathBank.load(spec)
    else:
        key = (
            _geometry_key(city),
            repr(config.rrt_config()),
            config.rrt_backend,
            config.max_cycles,
            spec,
            config.bank_seed,
        )
        if key not in _BANKS:
            _BANKS[key] = LandmarkPathBank.build(
                city, sampler, config.max_cycles, spec, config.bank_seed
            )
    return _BANKS[key]


def ensure_path_bank_file(
    path: str | os.PathLike[str],
    city: str | City,
    horizon: int,
    size: int,
    seed: int = 0,
    speed: float = DEFAULT_SPEED,
    backend: Literal["compiled", "ompl"] = "compiled",
) -> str:
    """Build the landmark path bank once and save it (``.npz``) unless the file exists; the
    experiment scripts pass the file to every agent (``runner_path_bank=path``) so that worker
    processes load it instead of re-planning it."""
    path = os.fspath(path)
    if not os.path.exists(path):
        env = EnvConfig(city=load_city(city), max_cycles=horizon, speed=speed)
        c = env.resolved_city
        bank = LandmarkPathBank.build(
            c, make_path_sampler(c, AgentConfig(env=env, rrt_backend=backend)), horizon, size, seed
        )
        tmp = path + ".tmp.npz"
        bank.save(tmp)
        os.replace(tmp, path)
    return path


# -- process pool: one path sampler per worker process ----------------------------------------
_WORKER_MODEL: PlanningModel | None = None


def _build_model(city: City, config: AgentConfig, bank: LandmarkPathBank | None) -> PlanningModel:
    return PlanningModel(
        city, make_path_sampler(city, config), config.model, config.max_cycles, bank
    )


def _init_worker(city: City, config: AgentConfig, bank: LandmarkPathBank | None) -> None:
    global _WORKER_MODEL
    share_threads(config.workers)
    _WORKER_MODEL = _build_model(city, config, bank)


def _chaser_chunk(
    sit: Situation, level: int, n: int, L: int, seed: np.random.SeedSequence
) -> ChaserSamples:
    assert _WORKER_MODEL is not None, "worker not initialised"
    return _WORKER_MODEL.chaser(sit, level, n, L, np.random.default_rng(seed))


def _concat(parts: list[Any]) -> Any:
    """Concatenate particle collections (arrays, or NamedTuples of them) along the first axis."""
    first = parts[0]
    if first is None:
        return None
    if isinstance(first, tuple):
        return type(first)(*(_concat([p[i] for p in parts]) for i in range(len(first))))
    return np.concatenate(parts)


def _chunk_sizes(n: int, n_chunks: int) -> list[int]:
    n_chunks = min(n, n_chunks)
    base, extra = divmod(n, n_chunks)
    return [base + (i < extra) for i in range(n_chunks)]


class Decision(NamedTuple):
    """One decision of a level >= 1 agent, as a typed record (after BlackJAX's ``SMCInfo``:
    callers read these fields, never re-derive them).

    ``step`` is the inference core's :class:`~planners.inference.SMCStep`: for a chaser its
    ``proposed`` particles are the ``K`` weighted plans (:class:`~planners.models.ChaserSamples`,
    with their ``K x L`` runner samples and visibility counts) and ``particles`` the ``K``
    resampled ones; for a runner ``proposed`` are the ``n_candidates`` candidate paths
    (:class:`~planners.models.RunnerSamples`, with their ``M`` imagined chasers each) and one
    is resampled.  ``log_z``, ``ess`` and ``n_weights`` run over the levels whose weights the
    decision holds, outermost first: a chaser's ``(Z^C over K plans, Z^R over K L runner
    samples[, Z^C over their K L inner_M imagined chasers, level >= 2])``, a runner's ``(Z^R
    over its candidates, Z^C over their n M imagined chasers)``.
    """

    role: Role
    level: int
    t: int
    step: SMCStep
    log_z: tuple[float, ...]
    ess: tuple[float, ...]
    n_weights: tuple[int, ...]
    chosen: int
    gaze: float | None

    @property
    def fractional_ess(self) -> tuple[float, ...]:
        """``ess / n_weights`` per level."""
        return tuple(e / n for e, n in zip(self.ess, self.n_weights, strict=True))


def _levels(
    step: SMCStep, *inner: np.ndarray | None
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[int, ...]]:
    """``(log Z, ESS, count)`` per level: the SMC step's own, then one per array of inner log
    weights (any shape; ``None`` ends the list; all-zero weights give ``(-inf, 0)``)."""
    log_z, esss, counts = [step.log_z], [step.ess], [step.log_weights.size]
    for lw in inner:
        if lw is None:
            break
        flat = np.asarray(lw, dtype=np.float64).reshape(-1)
        log_z.append(float(log_mean_exp(flat)))
        esss.append(ess(flat))
        counts.append(flat.size)
    return tuple(log_z), tuple(esss), tuple(counts)


def belief_gaze(
    city: City,
    position: np.ndarray,
    targets: np.ndarray,
    log_w: np.ndarray,
    fov_deg: float,
    view_range: float,
    n_directions: int = 64,
) -> float | None:
    """The gaze that sees the most belief mass: among directions toward the heaviest samples
    and an even grid, the one whose cone (with line of sight) holds the largest total weight
    of ``targets``; ``None`` when no sample can be seen in any direction."""
    w = normalized_weights(log_w)
    d = targets - position
    top = np.argsort(-w, kind="stable")[:n_directions]
    cand = np.concatenate(
        [np.arctan2(d[top, 1], d[top, 0]), np.linspace(-math.pi, math.pi, 32, endpoint=False)]
    )
    for rng_ in (view_range, math.inf):
        vis = visible(city, position, cand[:, None], targets[None, :], fov_deg, rng_)
        score = vis.astype(np.float64) @ w
        if score.max() > 0:
            return float(cand[int(np.argmax(score))])
    return None


def _angle_to_action(angle: float) -> float:
    return float(((angle + math.pi) % (2 * math.pi) - math.pi) / math.pi)


@dataclass
class _Memory:
    """What the agent has seen this episode (rebuilt from observations)."""

    t: int = -1
    own: list[np.ndarray] = field(default_factory=list)
    chaser_seen: list[np.ndarray | None] = field(default_factory=list)
    plan: np.ndarray | None = None  # positions x_{plan_t} .. the agent follows
    plan_t: int = 0
    last_action: np.ndarray | None = None
    gaze: float = 0.0


_MOVE_TOLERANCE = 1e-5  # observed positions are float32: a move may exceed the speed by this


class PlannerAgent:
    """One agent of any role and level; see the module docstring.  Build with :func:`make_agent`.

    ``decision`` is the typed record of the last level >= 1 decision (:class:`Decision`, or
    ``None``); ``diagnostics`` is a plain dict built from it (for logs and scripts), and
    :meth:`overlays` draws it.
    """

    def __init__(self, role: Role, level: int, city: City, config: AgentConfig) -> None:
        self.role: Role = role
        self.level = level
        self.city = city
        self.config = config
        sampler = make_path_sampler(city, config)
        bank = get_path_bank(city, config, sampler)
        self.model = PlanningModel(city, sampler, config.model, config.max_cycles, bank)
        self._runner_start = city.landmark(config.runner_start) if config.runner_start else None
        self._pool: ProcessPoolExecutor | None = None
        self.rng = np.random.default_rng()
        self.decision: Decision | None = None
        self.diagnostics: dict[str, Any] = {}
        self._mem = _Memory()

    # -- the agent interface ---------------------------------------------------------------
    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start a new episode; ``seed`` fixes every draw the agent makes."""
        self.rng = np.random.default_rng(seed)
        self._mem = _Memory()
        self.decision = None
        self.diagnostics = {}

    def act(self, observation: np.ndarray, info: dict[str, Any] | None = None) -> np.ndarray:
        """The action for this observation (``Box(-1, 1, (3,))``: velocity / speed, gaze / pi).

        Raises
        ------
        ObservationError
            For an observation of the wrong shape, with NaN/inf entries, of the other role, or
            out of step order.
        EnvMismatchError
            When the observation shows that the env is not the one the agent was built for: a
            step beyond the agent's horizon, or an own move longer than the agent's speed.
        """
        obs = self._check_observation(observation)
        t = int(round(obs[OBS_T]))
        mem = self._mem
        if t == mem.t and mem.last_action is not None:
            return mem.last_action.copy()
        if t < mem.t or (t > 0 and mem.t < 0) or t > mem.t + 1:
            if t != 0:
                raise ObservationError(
                    f"observation at step {t} but the agent last acted at step {mem.t}; "
                    "call reset() at the start of each episode and act on every step"
                )
            self._mem = mem = _Memory()
        self._observe(obs, info, t)
        self._check_own_move()
        if t >= self.config.max_cycles:
            action = np.array([0.0, 0.0, _angle_to_action(mem.gaze)], dtype=np.float32)
        else:
            target = self._decide(obs, t)
            action = self._action_towards(target)
        mem.last_action = action
        return action.copy()

    def _check_observation(self, observation: Any) -> np.ndarray:
        try:
            obs = np.asarray(observation, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ObservationError(f"observation must be a numeric array: {exc}") from None
        if obs.shape != (OBS_DIM,):
            raise ObservationError(f"observation must have shape ({OBS_DIM},), got {obs.shape}")
        bad = ~np.isfinite(obs)
        if bad.any():
            raise ObservationError(
                f"observation has non-finite entries at indices {np.flatnonzero(bad).tolist()}"
            )
        role = "runner" if obs[OBS_ROLE] > 0.5 else "chaser"
        if role != self.role:
            raise ObservationError(f"a {self.role} agent was given the {role}'s observation")
        t = obs[OBS_T]
        if t < 0 or t != round(t):
            raise ObservationError(f"observation step must be an integer >= 0, got {t}")
        if t > self.config.max_cycles:
            raise EnvMismatchError(
                f"observation at step {int(t)} but the agent's horizon is "
                f"{self.config.max_cycles}: the env runs longer than the agent was built for "
                "(build it with make_agent(..., env=env) or the env's max_cycles)"
            )
        return obs

    def _check_own_move(self) -> None:
        own = self._mem.own
        if len(own) < 2:
            return
        moved = float(np.hypot(*(own[-1] - own[-2])))
        if moved > self.config.speed + _MOVE_TOLERANCE:
            raise EnvMismatchError(
                f"the agent moved {moved:.6g} in one step but its speed is "
                f"{self.config.speed:.6g}: the env is faster than the agent was built for "
                "(build it with make_agent(..., env=env) or the env's speed)"
            )

    def close(self) -> None:
        """Shut the worker pool down (also done at garbage collection)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_pool"] = None
        return state

    # -- memory ------------------------------------------------------------------------------
    def _observe(self, obs: np.ndarray, info: dict[str, Any] | None, t: int) -> None:
        mem = self._mem
        mem.t = t
        if info is not None and "position" in info:  # exact float64: always free
            pos = np.asarray(info["position"], dtype=np.float64).copy()
        else:
            pos = self._free(obs[OBS_X : OBS_Y + 1].copy())
        mem.own.append(pos)
        if self.role == "runner":
            seen = obs[OBS_OTHER_SEEN] > 0.5
            other = obs[OBS_OTHER_X : OBS_OTHER_Y + 1]
            mem.chaser_seen.append(self._free(other.copy()) if seen else None)
        if t == 0:
            g = obs[OBS_GAZE_COS : OBS_GAZE_SIN + 1]
            mem.gaze = float(math.atan2(g[1], g[0]))

    def _free(self, p: np.ndarray) -> np.ndarray:
        """Observations are float32: nudge a point that rounding put inside a wall back out."""
        if not self.city.in_building(p):
            return p
        from shapely import Point

        fp = self.city.footprint
        b = fp.boundary.interpolate(fp.boundary.project(Point(p)))
        out = np.array([b.x, b.y])
        step = out - p
        return out + 1e-9 * step / max(np.hypot(*step), 1e-15)

    def _chaser_past(self) -> np.ndarray:
        """Chaser positions x^C_0..x^C_t as known to this agent."""
        if self.role == "chaser":
            return np.array(self._mem.own)
        seen = self._mem.chaser_seen
        first = next((p for p in seen if p is not None), None)
        if first is None:  # never seen: imagine it at a random landmark
            first = self.city.landmark_xy[self.rng.integers(len(self.city.landmark_names))]
        past, last = [], first
        for p in seen:
            last = p if p is not None else last
            past.append(last)
        return np.array(past)

    # -- decisions ---------------------------------------------------------------------------
    def _decide(self, obs: np.ndarray, t: int) -> np.ndarray:
        if self.level == 0:
            return self._follow_naive(obs, t)
        if self.role == "runner":
            return self._runner_decision(obs, t)
        return self._chaser_decision(t)

    def _plan_position(self, t: int) -> np.ndarray | None:
        mem = self._mem
        if mem.plan is None:
            return None
        i = t - mem.plan_t
        if not (0 <= i < len(mem.plan) - 1):
            return None
        if np.hypot(*(mem.plan[i] - mem.own[-1])) > 1e-6:  # knocked off the plan
            return None
        return mem.plan[i + 1]

    def _goal(self, obs: np.ndarray) -> np.ndarray:
        return obs[OBS_GOAL_X : OBS_GOAL_Y + 1].astype(np.float64)

    def _follow_naive(self, obs: np.ndarray, t: int) -> np.ndarray:
        nxt = self._plan_position(t)
        if nxt is not None:
            return nxt
        pos = self._mem.own[-1]
        if self.role == "runner":
            goal = self._snap_landmark(self._goal(obs))
            if np.hypot(*(goal - pos)) <= 1e-9:
                return pos
        else:
            goal = self.city.landmark_xy[self.rng.integers(len(self.city.landmark_names))]
        path = self.model.sampler.sample_many(
            pos[None], goal[None], self._remaining(t) + 1, self.rng
        )[0]
        self._set_plan(path, t)
        return path[1]

    def _snap_landmark(self, p: np.ndarray) -> np.ndarray:
        """The observation holds the goal in float32: use the exact landmark it names."""
        d = np.hypot(*(self.city.landmark_xy - p).T)
        i = int(np.argmin(d))
        return self.city.landmark_xy[i].copy() if d[i] < 1e-5 else p

    def _remaining(self, t: int) -> int:
        return max(self.config.max_cycles - t, 1)

    def _set_plan(self, path: np.ndarray, t: int) -> None:
        self._mem.plan = path
        self._mem.plan_t = t

    def _runner_decision(self, obs: np.ndarray, t: int) -> np.ndarray:
        """Weigh ``n_candidates`` paths to the goal by their risk over ``M`` imagined chasers
        each (:meth:`PlanningModel.runner_risk`) and follow one drawn by weight: one SMC step
        of the inference core with ``n = 1``."""
        cfg = self.config
        mem = self._mem
        due = cfg.replan_every is not None and (t - mem.plan_t) >= cfg.replan_every
        nxt = self._plan_position(t)
        if nxt is not None and not due:
            return nxt
        pos = mem.own[-1]
        goal = self._snap_landmark(self._goal(obs))
        n = cfg.n_candidates
        past = np.array(mem.own[:-1]).reshape(t, 2)

        def propose(_: Any, rng: np.random.Generator) -> tuple[RunnerSamples, np.ndarray]:
            futures = self.model.sampler.sample_many(
                np.broadcast_to(pos, (n, 2)),
                np.broadcast_to(goal, (n, 2)),
                self._remaining(t) + 1,
                rng,
            )
            candidates = np.concatenate([np.broadcast_to(past, (n, t, 2)), futures], axis=1)
            sit = Situation(t, self._chaser_past())
            out = self.model.runner_risk(sit, candidates, self.level - 1, cfg.M, rng)
            return out, out.log_weights

        step = smc_step(None, propose, self.rng, n=1)
        samples: RunnerSamples = step.proposed
        assert samples.imagined_log_weights is not None
        pick = int(step.ancestors[0])
        self._set_plan(samples.paths[pick, t:], t)
        log_z, esss, counts = _levels(step, samples.imagined_log_weights)
        self._record(Decision(self.role, self.level, t, step, log_z, esss, counts, pick, None))
        return samples.paths[pick, t + 1]

    def _chaser_samples(self, sit: Situation, rng: np.random.Generator) -> ChaserSamples:
        cfg = self.config
        sizes = _chunk_sizes(cfg.K, cfg.n_chunks)
        seeds = np.random.SeedSequence(rng.integers(0, 2**63)).spawn(len(sizes))
        if cfg.workers == 1:
            parts = [
                self.model.chaser(sit, self.level, n, cfg.L, np.random.default_rng(s))
                for n, s in zip(sizes, seeds, strict=True)
            ]
        else:
            pool = self._get_pool()
            futs = [
                pool.submit(_chaser_chunk, sit, self.level, n, cfg.L, s)
                for n, s in zip(sizes, seeds, strict=True)
            ]
            parts = [f.result() for f in futs]
        return cast(ChaserSamples, _concat(parts))

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.config.workers,
                mp_context=mp.get_context("spawn"),
                initializer=_init_worker,
                initargs=(self.city, self.config, self.model.bank),
            )
        return self._pool

    def _chaser_decision(self, t: int) -> np.ndarray:
        """One SMC step of the inference core over the chaser's own moves: ``K`` weighted
        plans from its true position, ``K`` ancestors resampled by weight; the move is the
        next position of the first one.  The gaze looks at the weighted runner samples."""
        cfg = self.config
        sit = Situation(t, self._chaser_past(), self._runner_start)

        def propose(situation: Situation, rng: np.random.Generator) -> tuple[ChaserSamples, Any]:
            out = self._chaser_samples(situation, rng)
            return out, out.log_weights

        step = smc_step(sit, propose, self.rng, n=cfg.K)
        samples: ChaserSamples = step.proposed
        chosen = int(step.ancestors[0])
        target = samples.paths[chosen, t + 1]
        runners = samples.runners
        assert runners is not None
        r_logw = runners.log_weights.reshape(-1)
        belief = runners.paths[:, :, t + 1].reshape(-1, 2)
        gaze = None
        if cfg.gaze == "belief" and np.isfinite(r_logw).any():
            mc = cfg.model
            gaze = belief_gaze(self.city, target, belief, r_logw, mc.fov_deg, mc.view_range)
        if gaze is None:
            move = target - self._mem.own[-1]
            gaze = (
                float(math.atan2(move[1], move[0])) if np.hypot(*move) > 1e-12 else self._mem.gaze
            )
        self._mem.gaze = gaze
        log_z, esss, counts = _levels(step, r_logw, runners.imagined_log_weights)
        self._record(Decision(self.role, self.level, t, step, log_z, esss, counts, chosen, gaze))
        return target

    def _record(self, decision: Decision) -> None:
        """Keep the typed record and build the ``diagnostics`` dict from it."""
        self.decision = decision
        step = decision.step
        t = decision.t
        common: dict[str, Any] = {
            "role": decision.role,
            "level": decision.level,
            "t": t,
            "ess": decision.ess[0],
            "fractional_ess": decision.fractional_ess[0],
            "chosen": decision.chosen,
        }
        if decision.role == "runner":
            r: RunnerSamples = step.proposed
            assert r.imagined_chasers is not None
            self.diagnostics = {
                **common,
                "log_z": {"runner": decision.log_z[0]},
                "particles": r.paths,
                "log_weights": step.log_weights,
                "imagined_chasers": r.imagined_chasers.reshape(-1, *r.imagined_chasers.shape[2:]),
                "imagined_chaser_log_weights": r.imagined_log_weights,
            }
            return
        c: ChaserSamples = step.proposed
        runners = c.runners
        assert runners is not None
        imagined = runners.imagined_chasers
        if imagined is not None:  # (K, L, M, T+1, 2) -> (K, L M, T+1, 2)
            imagined = imagined.reshape(*imagined.shape[:1], -1, *imagined.shape[3:])
        self.diagnostics = {
            **common,
            "log_z": {"chaser": decision.log_z[0], "runner": decision.log_z[1]},
            "particles": step.particles.paths,
            "particle_log_weights": step.log_weights,
            "ancestors": step.ancestors,
            "runner_samples": runners.paths,
            "runner_log_weights": runners.log_weights,
            "visible_steps": c.visible_steps,
            "imagined_chasers": imagined,
            "belief_positions": runners.paths[:, :, t + 1].reshape(-1, 2),
            "belief_log_weights": runners.log_weights.reshape(-1),
            "gaze": decision.gaze,
        }

    # -- action ------------------------------------------------------------------------------
    def _action_towards(self, target: np.ndarray) -> np.ndarray:
        pos = self._mem.own[-1]
        step = (np.asarray(target, dtype=np.float64) - pos) / self.config.speed
        norm = float(np.hypot(*step))
        if norm > 1.0:  # planner steps have length speed; guard float round-off
            step /= norm
        if not (self.role == "chaser" and self.level >= 1) and norm > 1e-12:
            self._mem.gaze = float(math.atan2(step[1], step[0]))
        return np.array([step[0], step[1], _angle_to_action(self._mem.gaze)], dtype=np.float32)

    # -- rendering ---------------------------------------------------------------------------
    def overlays(self, max_paths: int = 32) -> dict[str, Any]:
        """Env render overlays of the last decision (imagined runner positions and paths,
        the chosen plan), as ``{key: pursuit_env.render.Overlay}``; built from
        :attr:`decision`."""
        from pursuit_env.render import Overlay

        d = self.decision
        out: dict[str, Any] = {}
        if d is None:
            return out
        t = d.t
        if d.role == "chaser":
            c: ChaserSamples = d.step.proposed
            runners = c.runners
            assert runners is not None
            belief = runners.paths[:, :, t + 1].reshape(-1, 2)
            w = normalized_weights(runners.log_weights.reshape(-1))
            heavy = np.argsort(-w, kind="stable")[:256]
            out["belief"] = Overlay(
                points=belief[heavy],
                color=(200, 0, 200),
                label="chaser's believed runner positions",
            )
            rs = runners.paths.reshape(-1, *runners.paths.shape[2:])
            out["imagined_runners"] = Overlay(
                paths=tuple(rs[i, t:] for i in heavy[:max_paths]),
                color=(230, 120, 230),
                alpha=0.35,
                label="runner paths the chaser imagines",
            )
            out["plans"] = Overlay(
                paths=tuple(p[t:] for p in d.step.particles.paths[:max_paths]),
                color=(20, 150, 70),
                alpha=0.35,
                label="chaser's plans (resampled)",
            )
        else:
            r: RunnerSamples = d.step.proposed
            assert r.imagined_chasers is not None
            imagined = r.imagined_chasers.reshape(-1, *r.imagined_chasers.shape[2:])
            out["imagined_chasers"] = Overlay(
                paths=tuple(p[t:] for p in imagined[:max_paths]),
                color=(0, 160, 190),
                alpha=0.35,
                label="chasers the runner imagines",
            )
        return out


AGENT_OPTIONS: dict[str, tuple[str, str]] = {
    # option: (the config it lands in, meaning)
    "K": ("AgentConfig", "chaser particles (level >= 1); the paper's 128"),
    "L": ("AgentConfig", "runner samples per chaser particle; the paper's 16"),
    "M": (
        "AgentConfig",
        "imagined level-(k-1) chasers per candidate path of the acting level >= 1 runner "
        "(its risk estimate is their log-mean-exp); 1 = the paper's single imagined chaser",
    ),
    "n_candidates": ("AgentConfig", "paths a level >= 1 runner weighs per (re)plan (our choice)"),
    "runner_start": ("AgentConfig", "a known runner start landmark for the chaser's model"),
    "gaze": ("AgentConfig", "the acting chaser's gaze: 'belief' (max belief mass) or 'motion'"),
    "replan_every": (
        "AgentConfig",
        "level >= 1 runner: re-plan every N steps; None = plan once (the paper's code)",
    ),
    "workers": ("AgentConfig", "processes evaluating the chaser's particles (0 or -1: all CPUs)"),
    "n_chunks": ("AgentConfig", "fixed work split of the particles (determinism across workers)"),
    "runner_path_bank": (
        "AgentConfig",
        "opt-in: a bank of this many RRT paths per landmark pair, or an .npz file",
    ),
    "bank_seed": ("AgentConfig", "seed of a built path bank"),
    "alpha": ("ModelConfig", "utility scale in exp(+-alpha T_visible); not in the paper, 1"),
    "fov_deg": ("ModelConfig", "view cone inside the models, 45"),
    "view_range": ("ModelConfig", "view range inside the models (the paper's code: 0.4)"),
    "model_gaze": ("ModelConfig", "imagined chasers look at the 'target' (paper) or 'motion'"),
    "inner_L": ("ModelConfig", "runner samples per imagined chaser of level >= 1 (depth >= 3)"),
    "inner_M": (
        "ModelConfig",
        "imagined chasers per runner sample inside the chaser's model (depth >= 2); 1",
    ),
    "condition_undetected": ("ModelConfig", "zero weight for runners the past would have seen"),
    "distinct_runner_goal": ("ModelConfig", "runner goal drawn from the other landmarks"),
    "max_cycles": ("EnvConfig", "the horizon T (the env's max_cycles, 28)"),
    "speed": ("EnvConfig", "distance per step (the env's speed, config.DEFAULT_SPEED)"),
    "env": ("AgentConfig", "the env's config (EnvConfig) or an env: horizon, speed and city"),
    "model": ("AgentConfig", "a ModelConfig (flat model options override its fields)"),
    "rrt": ("AgentConfig", "an RRTConfig for the path sampler (its speed becomes the env's)"),
    "rrt_backend": (
        "AgentConfig",
        "the path sampler's RRT: 'compiled' (default) or 'ompl' (the reference backend)",
    ),
}
"""Every keyword option of :func:`make_agent`: the config it lands in and its meaning."""

_MODEL_FIELDS = frozenset(f.name for f in fields(ModelConfig))
_ENV_FIELDS = frozenset({"max_cycles", "speed"})
_AGENT_FIELDS = frozenset(f.name for f in fields(AgentConfig))


def _env_config_of(env: Any) -> EnvConfig:
    """An :class:`EnvConfig` from a config or from an env (PettingZoo or Gym, wrapped or not)."""
    if isinstance(env, EnvConfig):
        return env
    for obj in (env, getattr(env, "unwrapped", None), getattr(env, "env", None)):
        cfg = getattr(obj, "config", None)
        if isinstance(cfg, EnvConfig):
            return cfg
    raise AgentConfigError(
        f"env must be a pursuit_env.EnvConfig or a pursuit env, got {type(env).__name__}"
    )


def agent_config(city: str | City | None = None, **options: Any) -> AgentConfig:
    """Map :func:`make_agent`'s flat keyword options onto the composed :class:`AgentConfig`.

    ``max_cycles``/``speed`` go to the env's config (or must agree with ``env`` when it is
    given), the :class:`ModelConfig` fields to ``model`` (overriding its fields), the rest to
    the agent's own fields.

    Raises
    ------
    UnknownOptionError
        For an option name that is not in :data:`AGENT_OPTIONS` (the message lists them).
    AgentConfigError, EnvMismatchError
        For a bad value, or a ``max_cycles``/``speed`` that contradicts the given env.
    """
    unknown = sorted(set(options) - set(AGENT_OPTIONS) - _AGENT_FIELDS)
    if unknown:
        hints = []
        for u in unknown:
            close = [o for o in AGENT_OPTIONS if o.lower() == u.lower()]
            close = close or difflib.get_close_matches(u, list(AGENT_OPTIONS), n=1, cutoff=0.6)
            if close:
                hints.append(f"{u!r}: did you mean {close[0]!r}?")
        hint = f" ({'; '.join(hints)})" if hints else ""
        raise UnknownOptionError(
            f"unknown agent option(s) {unknown}{hint}; "
            f"known options: {', '.join(sorted(AGENT_OPTIONS | dict.fromkeys(_AGENT_FIELDS)))}"
        )
    opts = dict(options)
    env_given = opts.pop("env", None)
    env_opts = {k: opts.pop(k) for k in sorted(_ENV_FIELDS & set(opts))}
    env: EnvConfig
    if env_given is not None:
        env = _env_config_of(env_given)
        for k, v in env_opts.items():
            if v != getattr(env, k):
                raise EnvMismatchError(
                    f"{k}={v!r} contradicts the env's {k}={getattr(env, k)!r}; the agent takes "
                    f"its {k} from the env (leave the option out)"
                )
    else:
        try:
            env = EnvConfig(city=city if city is not None else "bremen", **env_opts)
        except ConfigError as exc:
            raise AgentConfigError(f"bad env option: {exc}") from exc
    model = opts.pop("model", None)
    if model is None:
        model = ModelConfig()
    elif not isinstance(model, ModelConfig):
        raise AgentConfigError(f"model must be a ModelConfig, got {model!r}")
    model_opts = {k: opts.pop(k) for k in _MODEL_FIELDS & set(opts)}
    if model_opts:
        model = dataclasses.replace(model, **model_opts)
    if opts.get("workers") in (0, -1):
        opts["workers"] = os.cpu_count() or 1
    return AgentConfig(env=env, model=model, **opts)


def make_agent(
    role: Role, level: int | str, city: str | City | None = None, **options: Any
) -> PlannerAgent:
    """Build a planner agent: ``make_agent("chaser", "smart", K=128, L=16)``.

    ``role`` is ``"chaser"`` or ``"runner"``; ``level`` an int ``>= 0`` or a name (chaser:
    naive/smart/smartest, runner: naive/smarter/smartest); ``city`` the map the agent knows
    (default: the env's city, else ``"bremen"``).  The options are those of
    :data:`AGENT_OPTIONS`, flat (``K=..., alpha=..., max_cycles=...``) or composed
    (``model=ModelConfig(...), rrt=RRTConfig(...)``); ``env=`` an :class:`EnvConfig` or an env
    gives the horizon and the speed (without it they are the env's defaults, or the flat
    ``max_cycles``/``speed``).

    Raises
    ------
    UnknownOptionError
        An unknown option name (a ``TypeError``; the message lists the known options).
    AgentConfigError
        A bad role, level or option value (a ``ValueError``).
    EnvMismatchError
        ``max_cycles``/``speed`` contradicting ``env``.
    """
    lvl = parse_level(role, level)
    config = agent_config(city, **options)
    if city is None or "env" not in options:  # the env's city (built from ``city`` if given)
        agent_city = config.env.resolved_city
    else:  # the agent knows its own map, the env gives the game's constants
        agent_city = load_city(city)
    return PlannerAgent(role, lvl, agent_city, config)


def agent_options(config: AgentConfig) -> dict[str, Any]:
    """The config as flat keyword options of :func:`make_agent` (for logs), the inverse of
    :func:`agent_config` up to the env's fields other than ``max_cycles`` and ``speed``."""
    out: dict[str, Any] = {
        f.name: getattr(config, f.name)
        for f in fields(AgentConfig)
        if f.name not in ("env", "model")
    }
    out.update(dataclasses.asdict(config.model))
    out["max_cycles"], out["speed"] = config.max_cycles, config.speed
    return out
